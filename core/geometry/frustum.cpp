#include "core/geometry/frustum.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include "core/geometry/parallel.hpp"
#include "runtime/error.hpp"

namespace rayonet {

ScalarGrid frustum_to_grid(const std::vector<float>& probs, int S, int M, int nx, int ny, const FrustumDepths& depths,
                           int num_threads) {
  if (S < 2 || M < 2 || nx < 2 || ny < 2)
    throw Error("frustum_to_grid: need S, M, nx, ny >= 2 (got S " + std::to_string(S) + ", M " + std::to_string(M) +
                ", grid " + std::to_string(nx) + " x " + std::to_string(ny) + ")");
  if (probs.size() != static_cast<std::size_t>(S) * S * M)
    throw Error("frustum_to_grid: " + std::to_string(probs.size()) + " probabilities, expected S*S*M = " +
                std::to_string(static_cast<std::size_t>(S) * S * M));
  if (!(depths.d_min > 0 && depths.d_max > depths.d_min))
    throw Error("frustum_to_grid: need 0 < d_min < d_max");

  ScalarGrid grid(nx, ny, M);
  parallel_chunks(M, num_threads, [&](int, int k0, int k1) {
    // Per slice, the ray-grid column and weight of each grid column (the same for every row).
    std::vector<int> u0(static_cast<std::size_t>(nx));
    std::vector<float> wu(static_cast<std::size_t>(nx));
    for (int k = k0; k < k1; ++k) {
      const float ratio = depths.d_max / depths.depth(k, M);
      int i_begin = nx, i_end = 0;  // the columns inside the frustum, a contiguous range
      for (int i = 0; i < nx; ++i) {
        const float gu = 2.0f * i / (nx - 1) - 1.0f;
        const float pu = (gu * ratio + 1.0f) * 0.5f * (S - 1);
        if (!(pu >= 0.0f && pu <= S - 1)) continue;
        u0[static_cast<std::size_t>(i)] = std::min(static_cast<int>(pu), S - 2);
        wu[static_cast<std::size_t>(i)] = pu - u0[static_cast<std::size_t>(i)];
        i_begin = std::min(i_begin, i);
        i_end = i + 1;
      }
      for (int j = 0; j < ny; ++j) {
        const float gv = 2.0f * j / (ny - 1) - 1.0f;
        const float pv = (gv * ratio + 1.0f) * 0.5f * (S - 1);  // ray-grid row coordinate
        if (!(pv >= 0.0f && pv <= S - 1)) continue;
        const int v0 = std::min(static_cast<int>(pv), S - 2);
        const float wv = pv - v0;
        const float* row0 = &probs[static_cast<std::size_t>(v0) * S * M + k];
        const float* row1 = row0 + static_cast<std::size_t>(S) * M;
        for (int i = i_begin; i < i_end; ++i) {
          const std::size_t u = static_cast<std::size_t>(u0[static_cast<std::size_t>(i)]) * M;
          const float w = wu[static_cast<std::size_t>(i)];
          grid(i, j, k) = (1 - wv) * ((1 - w) * row0[u] + w * row0[u + M]) + wv * ((1 - w) * row1[u] + w * row1[u + M]);
        }
      }
    }
  });
  return grid;
}

}  // namespace rayonet

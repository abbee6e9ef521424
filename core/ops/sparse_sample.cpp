#include "core/ops/sparse_sample.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "core/ops/int_cast.hpp"
#include "core/ops/kernel_args.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

struct AxisTap {
  std::int64_t index[2];
  double weight[2];
};

// grid_sample's two taps along an axis of `size` pixels at coordinate u (border clamp,
// align_corners); the upper tap has weight 0 at the last pixel.
AxisTap sample_taps(double u, std::int64_t size) {
  const double x = std::clamp(u * static_cast<double>(size - 1), 0.0, static_cast<double>(size - 1));
  const auto x0 = static_cast<std::int64_t>(x);
  const double f = x - static_cast<double>(x0);
  return {{x0, std::min(x0 + 1, size - 1)}, {1 - f, f}};
}

// The align_corners upsample's two taps of output index o from `in` to `out`.
AxisTap upsample_taps(std::int64_t o, std::int64_t in, std::int64_t out) {
  const double scale = out > 1 ? static_cast<double>(in - 1) / static_cast<double>(out - 1) : 0.0;
  const double s = static_cast<double>(o) * scale;
  const std::int64_t i0 = std::min(static_cast<std::int64_t>(s), in - 1);
  const double f = s - static_cast<double>(i0);
  return {{i0, std::min(i0 + 1, in - 1)}, {1 - f, f}};
}

// Weights of the small-map indices along one axis for a ray at u: sample the upsampled axis,
// then each sampled index reads the small axis.
std::map<std::int64_t, double> axis_weights(double u, std::int64_t small, std::int64_t up) {
  std::map<std::int64_t, double> out;
  const AxisTap s = sample_taps(u, up);
  for (int i = 0; i < 2; ++i) {
    if (s.weight[i] == 0) continue;
    if (small == up) {
      out[s.index[i]] += s.weight[i];
      continue;
    }
    const AxisTap t = upsample_taps(s.index[i], small, up);
    for (int j = 0; j < 2; ++j)
      if (t.weight[j] != 0) out[t.index[j]] += s.weight[i] * t.weight[j];
  }
  return out;
}

// The map an index samples: [B, Ch, h, w] with B, h and w the index's.
void check_map(const char* op, const char* name, const Tensor& t, const SparseSampleIndex& index) {
  if (t.rank() != 4 || t.dim(0) != index.batch || t.dim(2) != index.height || t.dim(3) != index.width || t.dim(1) < 1)
    throw Error(std::string(op) + ": " + name + " must be [" + std::to_string(index.batch) + ", Ch, " +
                std::to_string(index.height) + ", " + std::to_string(index.width) + "], got " +
                shape_string(t.shape()));
}

void check_columns(const char* op, const Tensor& t, std::int64_t rows, std::int64_t col, std::int64_t ch) {
  if (t.rank() != 2 || t.dim(0) != rows || col < 0 || col + ch > t.dim(1))
    throw Error(std::string(op) + ": needs a [" + std::to_string(rows) + ", >= " + std::to_string(col + ch) +
                "] row tensor, got " + shape_string(t.shape()));
}

}  // namespace

SparseSampleIndex sparse_sample_index(Context& ctx, const std::vector<float>& coords, std::int64_t batch,
                                      std::int64_t rays, std::int64_t h, std::int64_t w, std::int64_t up_h,
                                      std::int64_t up_w) {
  if (batch <= 0 || rays <= 0 || h <= 0 || w <= 0 || up_h < h || up_w < w)
    throw Error("sparse_sample_index: needs B, T, h, w > 0 and an upsampled size at least the map's");
  if (static_cast<std::int64_t>(coords.size()) != batch * rays * 2)
    throw Error("sparse_sample_index: " + std::to_string(coords.size()) + " coordinates for B * T = " +
                std::to_string(batch * rays) + " rays");
  if (batch * rays * 16 > INT32_MAX || batch * h * w >= INT32_MAX)
    throw Error("sparse_sample_index: too large for 32-bit indexing");
  for (const float c : coords)
    if (!std::isfinite(c)) throw Error("sparse_sample_index: coordinates must be finite");

  const std::int64_t pixels = h * w, total = batch * rays;
  std::vector<int> ray_start{0}, ray_pixel;
  std::vector<float> ray_weight;
  std::vector<int> pixel_count(static_cast<std::size_t>(batch * pixels + 1), 0);
  for (std::int64_t r = 0; r < total; ++r) {
    const auto wx = axis_weights(coords[static_cast<std::size_t>(2 * r)], w, up_w);
    const auto wy = axis_weights(coords[static_cast<std::size_t>(2 * r + 1)], h, up_h);
    for (const auto& [y, a] : wy)
      for (const auto& [x, b] : wx) {
        ray_pixel.push_back(static_cast<int>(y * w + x));
        ray_weight.push_back(static_cast<float>(a * b));
        ++pixel_count[static_cast<std::size_t>((r / rays) * pixels + y * w + x + 1)];
      }
    ray_start.push_back(static_cast<int>(ray_pixel.size()));
  }
  // The transpose by counting sort; rays are visited in increasing order.
  for (std::size_t q = 1; q < pixel_count.size(); ++q) pixel_count[q] += pixel_count[q - 1];
  std::vector<int> next(pixel_count.begin(), pixel_count.end() - 1), entry_ray(ray_pixel.size());
  std::vector<float> entry_weight(ray_pixel.size());
  for (std::int64_t r = 0; r < total; ++r)
    for (int e = ray_start[static_cast<std::size_t>(r)]; e < ray_start[static_cast<std::size_t>(r + 1)]; ++e) {
      const int slot = next[static_cast<std::size_t>((r / rays) * pixels + ray_pixel[static_cast<std::size_t>(e)])]++;
      entry_ray[static_cast<std::size_t>(slot)] = static_cast<int>(r);
      entry_weight[static_cast<std::size_t>(slot)] = ray_weight[static_cast<std::size_t>(e)];
    }
  return {batch,
          rays,
          h,
          w,
          ctx.upload(ray_start),
          ctx.upload(ray_pixel),
          ctx.upload(ray_weight),
          ctx.upload(pixel_count),
          ctx.upload(entry_ray),
          ctx.upload(entry_weight)};
}

void sparse_sample_forward(Context& ctx, const SparseSampleIndex& index, const Tensor& features, Tensor& out,
                           std::int64_t col) {
  if (index.ray_start.empty()) throw Error("sparse_sample_forward: index was not built (use sparse_sample_index)");
  check_map("sparse_sample_forward", "features", features, index);
  const std::int64_t ch = features.dim(1), total = index.batch * index.rays;
  check_columns("sparse_sample_forward", out, total, col, ch);
  launch(ctx, ctx.kernel("sparse_sample.cl", "sparse_sample_forward"),
         {static_cast<std::size_t>(ch), static_cast<std::size_t>(total)}, {64, 1},
         KernelArgs()
             .arg("channels", ch)
             .arg("pixels", index.height * index.width)
             .arg("rays_per_image", index.rays)
             .arg("total_rays", total)
             .arg("ray_start", index.ray_start)
             .arg("ray_pixel", index.ray_pixel)
             .arg("ray_weight", index.ray_weight)
             .arg("features", features)
             .arg("out", operand(out, col))
             .arg("o_ld", out.dim(1))
             .list());
}

void sparse_sample_backward(Context& ctx, const SparseSampleIndex& index, const Tensor& dout, Tensor& dfeatures,
                            std::int64_t col) {
  if (index.pixel_start.empty()) throw Error("sparse_sample_backward: index was not built (use sparse_sample_index)");
  check_map("sparse_sample_backward", "dfeatures", dfeatures, index);
  const std::int64_t ch = dfeatures.dim(1), pixels = index.height * index.width;
  check_columns("sparse_sample_backward", dout, index.batch * index.rays, col, ch);
  launch(ctx, ctx.kernel("sparse_sample.cl", "sparse_sample_backward"),
         {static_cast<std::size_t>(pixels), static_cast<std::size_t>((ch + 15) / 16), static_cast<std::size_t>(index.batch)},
         {16, 1, 1},
         KernelArgs()
             .arg("channels", ch)
             .arg("pixels", pixels)
             .arg("pixel_start", index.pixel_start)
             .arg("entry_ray", index.entry_ray)
             .arg("entry_weight", index.entry_weight)
             .arg("dout", operand(dout, col))
             .arg("d_ld", dout.dim(1))
             .arg("dfeatures", dfeatures)
             .list());
}

}  // namespace rayonet

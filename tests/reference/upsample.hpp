// Host reference for core/ops/upsample: bilinear resize with align_corners=True in double.
// Maps are NCHW flattened; `planes` = N * C.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace rayonet::reference {

// Output index o of a resize from `in` to `out` reads (i0, i1) with weight w1 on i1.
struct Taps {
  int i0, i1;
  double w1;
};

inline Taps upsample_taps(int o, int in, int out) {
  const double scale = out > 1 ? static_cast<double>(in - 1) / (out - 1) : 0.0;
  const double s = o * scale;
  const int i0 = std::min(static_cast<int>(std::floor(s)), in - 1);
  return {i0, std::min(i0 + 1, in - 1), s - i0};
}

inline std::vector<double> upsample_bilinear_forward(const std::vector<double>& x, int planes, int h, int w, int out_h,
                                                     int out_w) {
  std::vector<double> y(static_cast<std::size_t>(planes) * out_h * out_w);
  for (int p = 0; p < planes; ++p)
    for (int oy = 0; oy < out_h; ++oy)
      for (int ox = 0; ox < out_w; ++ox) {
        const Taps ty = upsample_taps(oy, h, out_h), tx = upsample_taps(ox, w, out_w);
        const auto at = [&](int yy, int xx) { return x[(static_cast<std::size_t>(p) * h + yy) * w + xx]; };
        y[(static_cast<std::size_t>(p) * out_h + oy) * out_w + ox] =
            (1 - ty.w1) * ((1 - tx.w1) * at(ty.i0, tx.i0) + tx.w1 * at(ty.i0, tx.i1)) +
            ty.w1 * ((1 - tx.w1) * at(ty.i1, tx.i0) + tx.w1 * at(ty.i1, tx.i1));
      }
  return y;
}

// The adjoint of the forward, as a scatter of each output gradient onto its four taps.
inline std::vector<double> upsample_bilinear_backward(const std::vector<double>& dy, int planes, int h, int w,
                                                      int out_h, int out_w) {
  std::vector<double> dx(static_cast<std::size_t>(planes) * h * w);
  for (int p = 0; p < planes; ++p)
    for (int oy = 0; oy < out_h; ++oy)
      for (int ox = 0; ox < out_w; ++ox) {
        const Taps ty = upsample_taps(oy, h, out_h), tx = upsample_taps(ox, w, out_w);
        const double g = dy[(static_cast<std::size_t>(p) * out_h + oy) * out_w + ox];
        const auto add = [&](int yy, int xx, double wt) {
          dx[(static_cast<std::size_t>(p) * h + yy) * w + xx] += wt * g;
        };
        add(ty.i0, tx.i0, (1 - ty.w1) * (1 - tx.w1));
        add(ty.i0, tx.i1, (1 - ty.w1) * tx.w1);
        add(ty.i1, tx.i0, ty.w1 * (1 - tx.w1));
        add(ty.i1, tx.i1, ty.w1 * tx.w1);
      }
  return dx;
}

}  // namespace rayonet::reference

// Host reference for core/ops/sample: torch grid_sample(bilinear, border, align_corners=True)
// at grid (2u - 1, 2v - 1), in double. features [B, Ch, H, W] and coords [B, T, 2] flattened;
// out [B * T, Ch].
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace rayonet::reference {

struct SampleDims {
  int batch, channels, height, width, rays;
};

// Calls visit(ray, channel-0 offset of the pixel in the image, weight) for the four taps of
// every ray (weights of taps past the border are 0 and skipped).
template <class Visit>
void for_each_sample_tap(const std::vector<double>& coords, const SampleDims& d, Visit&& visit) {
  for (int r = 0; r < d.batch * d.rays; ++r) {
    const double x = std::clamp(coords[2 * r] * (d.width - 1), 0.0, d.width - 1.0);
    const double y = std::clamp(coords[2 * r + 1] * (d.height - 1), 0.0, d.height - 1.0);
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double wx = x - x0, wy = y - y0;
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const double w = (dy ? wy : 1 - wy) * (dx ? wx : 1 - wx);
        if (x0 + dx < d.width && y0 + dy < d.height) visit(r, (y0 + dy) * d.width + x0 + dx, w);
      }
  }
}

inline std::vector<double> grid_sample_forward(const std::vector<double>& features, const std::vector<double>& coords,
                                               const SampleDims& d) {
  std::vector<double> out(static_cast<std::size_t>(d.batch) * d.rays * d.channels);
  const std::size_t plane = static_cast<std::size_t>(d.height) * d.width;
  for_each_sample_tap(coords, d, [&](int r, int pixel, double w) {
    const int b = r / d.rays;
    for (int c = 0; c < d.channels; ++c)
      out[static_cast<std::size_t>(r) * d.channels + c] +=
          w * features[(static_cast<std::size_t>(b) * d.channels + c) * plane + pixel];
  });
  return out;
}

// The adjoint: each ray's gradient scattered onto its taps.
inline std::vector<double> grid_sample_backward(const std::vector<double>& dout, const std::vector<double>& coords,
                                                const SampleDims& d) {
  const std::size_t plane = static_cast<std::size_t>(d.height) * d.width;
  std::vector<double> df(static_cast<std::size_t>(d.batch) * d.channels * plane);
  for_each_sample_tap(coords, d, [&](int r, int pixel, double w) {
    const int b = r / d.rays;
    for (int c = 0; c < d.channels; ++c)
      df[(static_cast<std::size_t>(b) * d.channels + c) * plane + pixel] +=
          w * dout[static_cast<std::size_t>(r) * d.channels + c];
  });
  return df;
}

}  // namespace rayonet::reference

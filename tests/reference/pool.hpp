// Host reference for max pooling and global average pooling, NCHW: plain loops in double.
// Backward passes are scatters, independently of the kernels' gathers.
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

namespace rayonet::reference {

struct PoolDims {
  int n, c, h, w, kernel, stride, pad;
  int oh() const { return (h + 2 * pad - kernel) / stride + 1; }
  int ow() const { return (w + 2 * pad - kernel) / stride + 1; }
  std::size_t planes() const { return static_cast<std::size_t>(n) * c; }
  std::size_t hw() const { return static_cast<std::size_t>(h) * w; }
  std::size_t x_size() const { return planes() * hw(); }
  std::size_t y_size() const { return planes() * oh() * ow(); }
};

struct MaxPoolResult {
  std::vector<double> y;
  std::vector<int> indices;  // h * W + w within the input plane
};

// Padding never wins; the first maximum in row-major window order does, or a NaN (as in PyTorch).
template <class T>
MaxPoolResult maxpool2d_forward(const PoolDims& d, const std::vector<T>& in) {
  MaxPoolResult r{std::vector<double>(d.y_size()), std::vector<int>(d.y_size())};
  std::size_t out = 0;
  for (std::size_t plane = 0; plane < d.planes(); ++plane)
    for (int oy = 0; oy < d.oh(); ++oy)
      for (int ox = 0; ox < d.ow(); ++ox, ++out) {
        double best = 0;
        int arg = -1;
        for (int i = 0; i < d.kernel; ++i)
          for (int j = 0; j < d.kernel; ++j) {
            const int h = oy * d.stride - d.pad + i, w = ox * d.stride - d.pad + j;
            if (h < 0 || h >= d.h || w < 0 || w >= d.w) continue;
            const double v = in[plane * d.hw() + static_cast<std::size_t>(h * d.w + w)];
            if (arg < 0 || v > best || std::isnan(v)) {
              best = v;
              arg = h * d.w + w;
            }
          }
        r.y[out] = best;
        r.indices[out] = arg;
      }
  return r;
}

// Each dy goes to the input pixel its index names.
template <class T>
std::vector<double> maxpool2d_backward(const PoolDims& d, const std::vector<T>& dy, const std::vector<int>& indices) {
  std::vector<double> dx(d.x_size(), 0.0);
  const std::size_t out_plane = static_cast<std::size_t>(d.oh()) * d.ow();
  for (std::size_t i = 0; i < dy.size(); ++i)
    dx[(i / out_plane) * d.hw() + static_cast<std::size_t>(indices[i])] += dy[i];
  return dx;
}

template <class T>
std::vector<double> global_avgpool_forward(const PoolDims& d, const std::vector<T>& in) {
  std::vector<double> y(d.planes(), 0.0);
  for (std::size_t i = 0; i < in.size(); ++i) y[i / d.hw()] += in[i];
  for (double& v : y) v /= static_cast<double>(d.hw());
  return y;
}

template <class T>
std::vector<double> global_avgpool_backward(const PoolDims& d, const std::vector<T>& dy) {
  std::vector<double> dx(d.x_size());
  for (std::size_t i = 0; i < dx.size(); ++i) dx[i] = dy[i / d.hw()] / static_cast<double>(d.hw());
  return dx;
}

}  // namespace rayonet::reference

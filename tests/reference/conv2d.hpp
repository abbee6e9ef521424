// Host reference for conv2d, NCHW: plain loops in double. The backward passes are written as
// scatters (the transpose of the forward loop), independently of the kernels' gathers.
#pragma once

#include <cstddef>
#include <vector>

namespace rayonet::reference {

struct Conv2dDims {
  int n, cin, h, w, cout, kh, kw, stride, pad;
  int oh() const { return (h + 2 * pad - kh) / stride + 1; }
  int ow() const { return (w + 2 * pad - kw) / stride + 1; }
  std::size_t x_size() const { return static_cast<std::size_t>(n) * cin * h * w; }
  std::size_t w_size() const { return static_cast<std::size_t>(cout) * cin * kh * kw; }
  std::size_t y_size() const { return static_cast<std::size_t>(n) * cout * oh() * ow(); }
};

namespace detail {

// Calls f(x index, w index, y index) for every product of the convolution that touches the input.
template <class F>
void for_each_tap(const Conv2dDims& d, F f) {
  const int oh = d.oh(), ow = d.ow();
  for (int n = 0; n < d.n; ++n)
    for (int co = 0; co < d.cout; ++co)
      for (int y = 0; y < oh; ++y)
        for (int x = 0; x < ow; ++x)
          for (int ci = 0; ci < d.cin; ++ci)
            for (int i = 0; i < d.kh; ++i)
              for (int j = 0; j < d.kw; ++j) {
                const int h = y * d.stride - d.pad + i, w = x * d.stride - d.pad + j;
                if (h < 0 || h >= d.h || w < 0 || w >= d.w) continue;
                f(((static_cast<std::size_t>(n) * d.cin + ci) * d.h + h) * d.w + w,
                  ((static_cast<std::size_t>(co) * d.cin + ci) * d.kh + i) * d.kw + j,
                  ((static_cast<std::size_t>(n) * d.cout + co) * oh + y) * ow + x);
              }
}

}  // namespace detail

// bias may be null.
template <class T>
std::vector<double> conv2d_forward(const Conv2dDims& d, const std::vector<T>& x, const std::vector<T>& w,
                                   const std::vector<T>* bias) {
  std::vector<double> y(d.y_size(), 0.0);
  if (bias) {
    const std::size_t plane = static_cast<std::size_t>(d.oh()) * d.ow();
    for (std::size_t i = 0; i < y.size(); ++i) y[i] = (*bias)[(i / plane) % static_cast<std::size_t>(d.cout)];
  }
  detail::for_each_tap(d, [&](std::size_t xi, std::size_t wi, std::size_t yi) {
    y[yi] += static_cast<double>(x[xi]) * static_cast<double>(w[wi]);
  });
  return y;
}

template <class T>
std::vector<double> conv2d_backward_data(const Conv2dDims& d, const std::vector<T>& dy, const std::vector<T>& w) {
  std::vector<double> dx(d.x_size(), 0.0);
  detail::for_each_tap(d, [&](std::size_t xi, std::size_t wi, std::size_t yi) {
    dx[xi] += static_cast<double>(dy[yi]) * static_cast<double>(w[wi]);
  });
  return dx;
}

template <class T>
std::vector<double> conv2d_backward_weights(const Conv2dDims& d, const std::vector<T>& x, const std::vector<T>& dy) {
  std::vector<double> dw(d.w_size(), 0.0);
  detail::for_each_tap(d, [&](std::size_t xi, std::size_t wi, std::size_t yi) {
    dw[wi] += static_cast<double>(dy[yi]) * static_cast<double>(x[xi]);
  });
  return dw;
}

template <class T>
std::vector<double> conv2d_backward_bias(const Conv2dDims& d, const std::vector<T>& dy) {
  std::vector<double> db(static_cast<std::size_t>(d.cout), 0.0);
  const std::size_t plane = static_cast<std::size_t>(d.oh()) * d.ow();
  for (std::size_t i = 0; i < dy.size(); ++i) db[(i / plane) % static_cast<std::size_t>(d.cout)] += dy[i];
  return db;
}

}  // namespace rayonet::reference

// Host references for core/ops/pointwise (double precision).
#pragma once

#include <algorithm>
#include <vector>

namespace rayonet::reference {

inline std::vector<double> relu_forward(const std::vector<double>& x) {
  std::vector<double> y(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) y[i] = std::max(x[i], 0.0);
  return y;
}

inline std::vector<double> relu_backward(const std::vector<double>& x, const std::vector<double>& dy) {
  std::vector<double> dx(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) dx[i] = x[i] > 0 ? dy[i] : 0.0;
  return dx;
}

// y + alpha * x (add_forward is alpha = 1, scale_forward is y = 0).
inline std::vector<double> axpy(double alpha, const std::vector<double>& x, std::vector<double> y) {
  for (std::size_t i = 0; i < x.size(); ++i) y[i] += alpha * x[i];
  return y;
}

}  // namespace rayonet::reference

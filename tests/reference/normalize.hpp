// Host reference for core/ops/normalize: F.normalize(x, dim=1, eps) on row-major [rows, cols],
// in double.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace rayonet::reference {

inline std::vector<double> l2_normalize_forward(const std::vector<double>& x, int rows, int cols, double eps) {
  std::vector<double> y(x.size());
  for (int r = 0; r < rows; ++r) {
    const double* row = &x[static_cast<std::size_t>(r) * cols];
    double sq = 0;
    for (int c = 0; c < cols; ++c) sq += row[c] * row[c];
    const double d = std::max(std::sqrt(sq), eps);
    for (int c = 0; c < cols; ++c) y[static_cast<std::size_t>(r) * cols + c] = row[c] / d;
  }
  return y;
}

// dx = (dy - y (y . dy)) / n for n = ||x|| > eps, dy / eps otherwise.
inline std::vector<double> l2_normalize_backward(const std::vector<double>& x, const std::vector<double>& dy, int rows,
                                                 int cols, double eps) {
  std::vector<double> dx(x.size());
  for (int r = 0; r < rows; ++r) {
    const std::size_t o = static_cast<std::size_t>(r) * cols;
    double sq = 0;
    for (int c = 0; c < cols; ++c) sq += x[o + c] * x[o + c];
    const double n = std::sqrt(sq);
    if (n <= eps) {
      for (int c = 0; c < cols; ++c) dx[o + c] = dy[o + c] / eps;
      continue;
    }
    double ydy = 0;
    for (int c = 0; c < cols; ++c) ydy += x[o + c] / n * dy[o + c];
    for (int c = 0; c < cols; ++c) dx[o + c] = (dy[o + c] - x[o + c] / n * ydy) / n;
  }
  return dx;
}

}  // namespace rayonet::reference

// Host references for core/ops/loss (double precision). x: logits, y: targets, both
// row-major [rows, cols] flattened.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace rayonet::reference {

// sum of BCE-with-logits over all elements / rows.
inline double bce_with_logits(const std::vector<double>& x, const std::vector<double>& y, std::int64_t rows) {
  double s = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    s += std::max(x[i], 0.0) - x[i] * y[i] + std::log1p(std::exp(-std::fabs(x[i])));
  return s / static_cast<double>(rows);
}

inline std::vector<double> bce_with_logits_backward(const std::vector<double>& x, const std::vector<double>& y,
                                                    std::int64_t rows, double upstream) {
  std::vector<double> d(x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    d[i] = upstream * (1.0 / (1.0 + std::exp(-x[i])) - y[i]) / static_cast<double>(rows);
  return d;
}

// (|pred & gt|, |pred | gt|) with pred = sigmoid(x) >= threshold, gt = y >= 0.5.
inline std::pair<std::int64_t, std::int64_t> iou_counts(const std::vector<double>& x, const std::vector<double>& y,
                                                        double threshold) {
  std::int64_t inter = 0, uni = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const bool pred = 1.0 / (1.0 + std::exp(-x[i])) >= threshold, gt = y[i] >= 0.5;
    inter += pred && gt;
    uni += pred || gt;
  }
  return {inter, uni};
}

}  // namespace rayonet::reference

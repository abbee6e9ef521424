// Host reference for core/ops/adam: torch.optim.Adam's single-tensor update with default
// settings, in double.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace rayonet::reference {

struct AdamState {
  std::vector<double> p, m, v;
};

inline void adam_step(AdamState& s, const std::vector<double>& g, std::int64_t step, double lr, double beta1 = 0.9,
                      double beta2 = 0.999, double eps = 1e-8) {
  const double bias1 = 1 - std::pow(beta1, static_cast<double>(step));
  const double bias2 = 1 - std::pow(beta2, static_cast<double>(step));
  for (std::size_t i = 0; i < s.p.size(); ++i) {
    s.m[i] = beta1 * s.m[i] + (1 - beta1) * g[i];
    s.v[i] = beta2 * s.v[i] + (1 - beta2) * g[i] * g[i];
    const double m_hat = s.m[i] / bias1, v_hat = s.v[i] / bias2;
    s.p[i] -= lr * m_hat / (std::sqrt(v_hat) + eps);
  }
}

}  // namespace rayonet::reference

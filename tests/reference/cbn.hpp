// Host reference for conditional batch norm (+ optional ReLU) in double: x is [B * T, C],
// gamma and beta [B, C]; statistics over all B * T rows (see batchnorm.hpp).
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "tests/reference/batchnorm.hpp"

namespace rayonet::reference {

struct CbnForward {
  std::vector<double> out, pre, mean, inv_std;  // pre: before the ReLU
};

inline CbnForward cbn_forward(const std::vector<double>& x, std::int64_t B, std::int64_t T, std::int64_t C,
                              const std::vector<double>& gamma, const std::vector<double>& beta, bool relu,
                              std::vector<double>& running_mean, std::vector<double>& running_var, bool train) {
  const BnLayout l{B * T, C, 1};
  const auto bn = batchnorm_forward(x, l, {}, {}, running_mean, running_var, train);
  CbnForward f{std::vector<double>(x.size()), std::vector<double>(x.size()), bn.mean, bn.inv_std};
  for (std::int64_t r = 0; r < B * T; ++r)
    for (std::int64_t c = 0; c < C; ++c) {
      const auto k = static_cast<std::size_t>(r * C + c), j = static_cast<std::size_t>((r / T) * C + c);
      f.pre[k] = gamma[j] * bn.out[k] + beta[j];
      f.out[k] = relu ? std::max(f.pre[k], 0.0) : f.pre[k];
    }
  return f;
}

struct CbnBackward {
  std::vector<double> dx, dgamma, dbeta;
};

inline CbnBackward cbn_backward(const std::vector<double>& dout, const std::vector<double>& x, std::int64_t B,
                                std::int64_t T, std::int64_t C, const std::vector<double>& gamma, const CbnForward& f,
                                bool relu, bool train) {
  const std::size_t Cs = static_cast<std::size_t>(C);
  const double n = static_cast<double>(B * T);
  CbnBackward b{std::vector<double>(x.size()), std::vector<double>(gamma.size()), std::vector<double>(gamma.size())};
  std::vector<double> dxhat(x.size()), mean_dxhat(Cs), mean_dxhat_xhat(Cs);
  for (std::int64_t r = 0; r < B * T; ++r)
    for (std::int64_t c = 0; c < C; ++c) {
      const auto k = static_cast<std::size_t>(r * C + c), j = static_cast<std::size_t>((r / T) * C + c);
      const auto cc = static_cast<std::size_t>(c);
      const double g = relu && f.pre[k] <= 0 ? 0.0 : dout[k];
      const double xhat = (x[k] - f.mean[cc]) * f.inv_std[cc];
      b.dgamma[j] += g * xhat;
      b.dbeta[j] += g;
      dxhat[k] = g * gamma[j];
      mean_dxhat[cc] += dxhat[k] / n;
      mean_dxhat_xhat[cc] += dxhat[k] * xhat / n;
    }
  for (std::int64_t r = 0; r < B * T; ++r)
    for (std::int64_t c = 0; c < C; ++c) {
      const auto k = static_cast<std::size_t>(r * C + c), cc = static_cast<std::size_t>(c);
      const double xhat = (x[k] - f.mean[cc]) * f.inv_std[cc];
      b.dx[k] =
          train ? f.inv_std[cc] * (dxhat[k] - mean_dxhat[cc] - xhat * mean_dxhat_xhat[cc]) : f.inv_std[cc] * dxhat[k];
    }
  return b;
}

}  // namespace rayonet::reference

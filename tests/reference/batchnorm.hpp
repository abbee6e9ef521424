// Host reference for batch normalisation in double, on a tensor seen as [outer, C, inner]
// (NCHW: [N, C, H*W]; rows [R, C]: [R, C, 1]). PyTorch semantics: train mode normalises with
// the biased batch variance and moves the running variance towards the unbiased one.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace rayonet::reference {

struct BnLayout {
  std::int64_t outer, channels, inner;
  std::int64_t count() const { return outer * inner; }
  std::size_t index(std::int64_t o, std::int64_t c, std::int64_t i) const {
    return static_cast<std::size_t>((o * channels + c) * inner + i);
  }
};

struct BnForward {
  std::vector<double> out, mean, inv_std;  // mean, inv_std: what x was normalised with
};

// gamma and beta empty: not affine. running_mean / running_var are updated in train mode.
inline BnForward batchnorm_forward(const std::vector<double>& x, const BnLayout& l, const std::vector<double>& gamma,
                                   const std::vector<double>& beta, std::vector<double>& running_mean,
                                   std::vector<double>& running_var, bool train, double momentum = 0.1,
                                   double eps = 1e-5) {
  const auto C = static_cast<std::size_t>(l.channels);
  const double n = static_cast<double>(l.count());
  BnForward f{std::vector<double>(x.size()), std::vector<double>(C), std::vector<double>(C)};
  for (std::int64_t c = 0; c < l.channels; ++c) {
    const auto cc = static_cast<std::size_t>(c);
    double mean = running_mean[cc], var = running_var[cc];
    if (train) {
      double s = 0, ss = 0;
      for (std::int64_t o = 0; o < l.outer; ++o)
        for (std::int64_t i = 0; i < l.inner; ++i) s += x[l.index(o, c, i)];
      mean = s / n;
      for (std::int64_t o = 0; o < l.outer; ++o)
        for (std::int64_t i = 0; i < l.inner; ++i) ss += (x[l.index(o, c, i)] - mean) * (x[l.index(o, c, i)] - mean);
      var = ss / n;
      running_mean[cc] = (1 - momentum) * running_mean[cc] + momentum * mean;
      running_var[cc] = (1 - momentum) * running_var[cc] + momentum * var * n / (n - 1);
    }
    f.mean[cc] = mean;
    f.inv_std[cc] = 1 / std::sqrt(var + eps);
    for (std::int64_t o = 0; o < l.outer; ++o)
      for (std::int64_t i = 0; i < l.inner; ++i) {
        const std::size_t k = l.index(o, c, i);
        const double xhat = (x[k] - mean) * f.inv_std[cc];
        f.out[k] = gamma.empty() ? xhat : gamma[cc] * xhat + beta[cc];
      }
  }
  return f;
}

struct BnBackward {
  std::vector<double> dx, dgamma, dbeta;
};

// mean and inv_std as forward returned them; train says whether they were batch statistics.
inline BnBackward batchnorm_backward(const std::vector<double>& dout, const std::vector<double>& x, const BnLayout& l,
                                     const std::vector<double>& gamma, const std::vector<double>& mean,
                                     const std::vector<double>& inv_std, bool train) {
  const auto C = static_cast<std::size_t>(l.channels);
  const double n = static_cast<double>(l.count());
  BnBackward b{std::vector<double>(x.size()), std::vector<double>(C), std::vector<double>(C)};
  for (std::int64_t c = 0; c < l.channels; ++c) {
    const auto cc = static_cast<std::size_t>(c);
    const double g = gamma.empty() ? 1.0 : gamma[cc];
    double sum_dy = 0, sum_dy_xhat = 0;
    for (std::int64_t o = 0; o < l.outer; ++o)
      for (std::int64_t i = 0; i < l.inner; ++i) {
        const std::size_t k = l.index(o, c, i);
        sum_dy += dout[k];
        sum_dy_xhat += dout[k] * (x[k] - mean[cc]) * inv_std[cc];
      }
    b.dgamma[cc] = sum_dy_xhat;
    b.dbeta[cc] = sum_dy;
    for (std::int64_t o = 0; o < l.outer; ++o)
      for (std::int64_t i = 0; i < l.inner; ++i) {
        const std::size_t k = l.index(o, c, i);
        const double xhat = (x[k] - mean[cc]) * inv_std[cc];
        b.dx[k] = train ? g * inv_std[cc] * (dout[k] - sum_dy / n - xhat * sum_dy_xhat / n) : g * inv_std[cc] * dout[k];
      }
  }
  return b;
}

inline std::vector<double> to_double(const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); }

}  // namespace rayonet::reference

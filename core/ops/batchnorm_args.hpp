// The arguments of the kernels of kernels/batchnorm.cl, by name. Each list() writes them in
// the order the kernel declares them, the one place that order is written on the host (as
// core/ops/gemm_args.hpp does for the GEMM); offsets are in elements of their buffers' blocks.
#pragma once

#include <cstdint>
#include <vector>

#include "runtime/buffer.hpp"
#include "runtime/kernel_arg.hpp"

namespace rayonet {

// bn_stats_train: the running statistics updated from the batch's, and its inverse std.
struct BnStatsTrainArgs {
  std::int64_t channels = 0;
  float momentum = 0, eps = 0, unbias = 1;  // unbias: n / (n - 1), the batch variance's correction
  Buffer<float> mean;
  std::int64_t mean_off = 0;
  Buffer<float> var;
  std::int64_t var_off = 0;
  Buffer<float> running_mean;
  std::int64_t running_mean_off = 0;
  Buffer<float> running_var;
  std::int64_t running_var_off = 0;
  Buffer<float> inv_std;
  std::int64_t inv_std_off = 0;

  std::vector<KernelArg> list() const;
};

// bn_stats_eval: the running statistics as the saved mean and inverse std.
struct BnStatsEvalArgs {
  std::int64_t channels = 0;
  float eps = 0;
  Buffer<float> running_mean;
  std::int64_t running_mean_off = 0;
  Buffer<float> running_var;
  std::int64_t running_var_off = 0;
  Buffer<float> mean;
  std::int64_t mean_off = 0;
  Buffer<float> inv_std;
  std::int64_t inv_std_off = 0;

  std::vector<KernelArg> list() const;
};

// bn_forward: rows of `width` values, each of the channel (row / planes) % channels.
struct BnForwardArgs {
  std::int64_t width = 0, rows = 0, channels = 0, planes = 0;
  bool affine = false;  // gamma and beta given
  Buffer<float> x;
  std::int64_t x_off = 0;
  Buffer<float> mean;
  std::int64_t mean_off = 0;
  Buffer<float> inv_std;
  std::int64_t inv_std_off = 0;
  Buffer<float> gamma;
  std::int64_t gamma_off = 0;
  Buffer<float> beta;
  std::int64_t beta_off = 0;
  Buffer<float> out;
  std::int64_t out_off = 0;

  std::vector<KernelArg> list() const;
};

// bn_backward_params: dgamma and dbeta from the channel sums, and the coefficients of dx.
struct BnBackwardParamsArgs {
  std::int64_t channels = 0;
  bool train = false, affine = false;
  float inv_count = 1;
  Buffer<float> sum_dy;
  std::int64_t sum_dy_off = 0;
  Buffer<float> sum_dyxmu;
  std::int64_t sum_dyxmu_off = 0;
  Buffer<float> inv_std;
  std::int64_t inv_std_off = 0;
  Buffer<float> gamma;
  std::int64_t gamma_off = 0;
  Buffer<float> dgamma;
  std::int64_t dgamma_off = 0;
  Buffer<float> dbeta;
  std::int64_t dbeta_off = 0;
  Buffer<float> coef;
  std::int64_t coef_off = 0;

  std::vector<KernelArg> list() const;
};

// bn_backward_dx: dx from dy, x, the mean and the coefficients, in bn_forward's rows.
struct BnBackwardDxArgs {
  std::int64_t width = 0, rows = 0, channels = 0, planes = 0;
  Buffer<float> dy;
  std::int64_t dy_off = 0;
  Buffer<float> x;
  std::int64_t x_off = 0;
  Buffer<float> mean;
  std::int64_t mean_off = 0;
  Buffer<float> coef;
  std::int64_t coef_off = 0;
  Buffer<float> dx;
  std::int64_t dx_off = 0;

  std::vector<KernelArg> list() const;
};

}  // namespace rayonet

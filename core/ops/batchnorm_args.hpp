// The arguments of the kernels of kernels/batchnorm.cl, by name. Each list() writes them in
// the order the kernel declares them, the one place that order is written on the host (as
// core/ops/gemm_args.hpp does for the GEMM); offsets are in elements of their buffers' blocks.
#pragma once

#include <cstdint>
#include <vector>

#include "core/ops/batchnorm.hpp"
#include "core/ops/kernel_args.hpp"
#include "runtime/kernel_arg.hpp"

namespace rayonet {

// The operands of every kernel that normalises (bn_forward and those of kernels/cbn.cl), in
// the order they take them: x, the statistics it is normalised with, and gamma and beta
// (empty where the layer has none).
struct NormalizedOperands {
  Operand<float> x, mean, inv_std, gamma, beta;

  KernelArgs& add_to(KernelArgs& args) const;
};

NormalizedOperands normalized_operands(const Tensor& x, const BatchNormSaved& saved, const Tensor* gamma,
                                       const Tensor* beta);

// bn_stats_train: the running statistics updated from the batch's, and its inverse std.
struct BnStatsTrainArgs {
  std::int64_t channels = 0;
  float momentum = 0, eps = 0, unbias = 1;  // unbias: n / (n - 1), the batch variance's correction
  Operand<float> mean, var, running_mean, running_var, inv_std;

  std::vector<KernelArg> list() const;
};

// bn_stats_eval: the running statistics as the saved mean and inverse std.
struct BnStatsEvalArgs {
  std::int64_t channels = 0;
  float eps = 0;
  Operand<float> running_mean, running_var, mean, inv_std;

  std::vector<KernelArg> list() const;
};

// bn_forward: rows of `width` values, each of the channel (row / planes) % channels.
struct BnForwardArgs {
  std::int64_t width = 0, rows = 0, channels = 0, planes = 0;
  bool affine = false;  // gamma and beta given
  NormalizedOperands in;
  Operand<float> residual;  // empty: none
  bool relu = false;
  Operand<float> out;

  std::vector<KernelArg> list() const;
};

// bn_backward_params: dgamma and dbeta from the channel sums, and the coefficients of dx.
struct BnBackwardParamsArgs {
  std::int64_t channels = 0;
  bool train = false, affine = false;
  float inv_count = 1;
  Operand<float> sum_dy, sum_dyxmu, inv_std, gamma, dgamma, dbeta, coef;

  std::vector<KernelArg> list() const;
};

// bn_backward_dx: dx from dy, x, the mean and the coefficients, in bn_forward's rows.
struct BnBackwardDxArgs {
  std::int64_t width = 0, rows = 0, channels = 0, planes = 0;
  Operand<float> dy, x, mean, coef, dx;

  std::vector<KernelArg> list() const;
};

}  // namespace rayonet

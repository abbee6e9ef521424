#include "core/ops/batchnorm_args.hpp"

#include "core/ops/int_cast.hpp"

namespace rayonet {

namespace {

KernelArg int_arg(std::int64_t v) { return kernel_arg(to_int(v)); }

}  // namespace

std::vector<KernelArg> BnStatsTrainArgs::list() const {
  return {int_arg(channels), kernel_arg(momentum), kernel_arg(eps), kernel_arg(unbias),
          kernel_arg(mean), int_arg(mean_off), kernel_arg(var),
          int_arg(var_off), kernel_arg(running_mean), int_arg(running_mean_off),
          kernel_arg(running_var), int_arg(running_var_off), kernel_arg(inv_std),
          int_arg(inv_std_off)};
}

std::vector<KernelArg> BnStatsEvalArgs::list() const {
  return {int_arg(channels), kernel_arg(eps), kernel_arg(running_mean), int_arg(running_mean_off),
          kernel_arg(running_var), int_arg(running_var_off), kernel_arg(mean),
          int_arg(mean_off), kernel_arg(inv_std), int_arg(inv_std_off)};
}

std::vector<KernelArg> BnForwardArgs::list() const {
  return {int_arg(width), int_arg(rows), int_arg(channels), int_arg(planes), int_arg(affine),
          kernel_arg(x), int_arg(x_off), kernel_arg(mean), int_arg(mean_off),
          kernel_arg(inv_std), int_arg(inv_std_off), kernel_arg(gamma),
          int_arg(gamma_off), kernel_arg(beta), int_arg(beta_off), kernel_arg(out),
          int_arg(out_off)};
}

std::vector<KernelArg> BnBackwardParamsArgs::list() const {
  return {int_arg(channels), int_arg(train), kernel_arg(inv_count), int_arg(affine),
          kernel_arg(sum_dy), int_arg(sum_dy_off), kernel_arg(sum_dyxmu),
          int_arg(sum_dyxmu_off), kernel_arg(inv_std), int_arg(inv_std_off),
          kernel_arg(gamma), int_arg(gamma_off), kernel_arg(dgamma),
          int_arg(dgamma_off), kernel_arg(dbeta), int_arg(dbeta_off),
          kernel_arg(coef), int_arg(coef_off)};
}

std::vector<KernelArg> BnBackwardDxArgs::list() const {
  return {int_arg(width), int_arg(rows), int_arg(channels), int_arg(planes),
          kernel_arg(dy), int_arg(dy_off), kernel_arg(x), int_arg(x_off),
          kernel_arg(mean), int_arg(mean_off), kernel_arg(coef),
          int_arg(coef_off), kernel_arg(dx), int_arg(dx_off)};
}

}  // namespace rayonet

#include "core/ops/cbn_args.hpp"

#include "core/ops/int_cast.hpp"

namespace rayonet {

namespace {

KernelArg int_arg(std::int64_t v) { return kernel_arg(to_int(v)); }

}  // namespace

std::vector<KernelArg> CbnRowsArgs::forward_list() const {
  return {int_arg(rows), int_arg(channels), int_arg(rays_per_image), int_arg(relu),
          kernel_arg(x), int_arg(x_off), kernel_arg(mean), int_arg(mean_off),
          kernel_arg(inv_std), int_arg(inv_std_off), kernel_arg(gamma), int_arg(gamma_off),
          kernel_arg(beta), int_arg(beta_off), kernel_arg(out), int_arg(out_off)};
}

std::vector<KernelArg> CbnRowsArgs::backward_dx_list() const {
  return {int_arg(rows), int_arg(channels), int_arg(rays_per_image), int_arg(relu),
          kernel_arg(dout), int_arg(dout_off), kernel_arg(x), int_arg(x_off),
          kernel_arg(mean), int_arg(mean_off), kernel_arg(inv_std), int_arg(inv_std_off),
          kernel_arg(gamma), int_arg(gamma_off), kernel_arg(beta), int_arg(beta_off),
          kernel_arg(coef), int_arg(coef_off), kernel_arg(out), int_arg(out_off)};
}

std::vector<KernelArg> CbnBackwardPartialArgs::list() const {
  return {int_arg(images), int_arg(channels), int_arg(rays_per_image), int_arg(rows_per_block), int_arg(parts),
          int_arg(relu), kernel_arg(dout), int_arg(dout_off),
          kernel_arg(x), int_arg(x_off), kernel_arg(mean),
          int_arg(mean_off), kernel_arg(inv_std), int_arg(inv_std_off),
          kernel_arg(gamma), int_arg(gamma_off), kernel_arg(beta),
          int_arg(beta_off), kernel_arg(partials), int_arg(partials_off)};
}

std::vector<KernelArg> CbnBackwardParamsArgs::list() const {
  return {int_arg(images), int_arg(channels), int_arg(train), kernel_arg(inv_count),
          kernel_arg(inv_std), int_arg(inv_std_off), kernel_arg(gamma),
          int_arg(gamma_off), kernel_arg(dgamma), int_arg(dgamma_off),
          kernel_arg(dbeta), int_arg(dbeta_off), kernel_arg(coef),
          int_arg(coef_off)};
}

}  // namespace rayonet

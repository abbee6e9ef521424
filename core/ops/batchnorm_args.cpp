#include "core/ops/batchnorm_args.hpp"

#include "core/ops/kernel_args.hpp"

namespace rayonet {

KernelArgs& NormalizedOperands::add_to(KernelArgs& args) const {
  return args.arg(x).arg(mean).arg(inv_std).arg(gamma).arg(beta);
}

NormalizedOperands normalized_operands(const Tensor& x, const BatchNormSaved& saved, const Tensor* gamma,
                                       const Tensor* beta) {
  return {operand(x), operand(saved.mean), operand(saved.inv_std), operand(gamma), operand(beta)};
}

std::vector<KernelArg> BnStatsTrainArgs::list() const {
  return KernelArgs().arg(channels).arg(momentum).arg(eps).arg(unbias)
      .arg(mean).arg(var).arg(running_mean).arg(running_var).arg(inv_std).list();
}

std::vector<KernelArg> BnStatsEvalArgs::list() const {
  return KernelArgs().arg(channels).arg(eps).arg(running_mean).arg(running_var).arg(mean).arg(inv_std).list();
}

std::vector<KernelArg> BnForwardArgs::list() const {
  KernelArgs args;
  args.arg(width).arg(rows).arg(channels).arg(planes).arg(affine);
  in.add_to(args).arg(residual).arg(relu).arg(out);
  return args.list();
}

std::vector<KernelArg> BnBackwardParamsArgs::list() const {
  return KernelArgs().arg(channels).arg(train).arg(inv_count).arg(affine)
      .arg(sum_dy).arg(sum_dyxmu).arg(inv_std).arg(gamma).arg(dgamma).arg(dbeta).arg(coef).list();
}

std::vector<KernelArg> BnBackwardDxArgs::list() const {
  return KernelArgs().arg(width).arg(rows).arg(channels).arg(planes)
      .arg(dy).arg(x).arg(mean).arg(coef).arg(dx).list();
}

}  // namespace rayonet

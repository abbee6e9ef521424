#include "core/ops/cbn_args.hpp"

#include "core/ops/kernel_args.hpp"

namespace rayonet {

std::vector<KernelArg> CbnRowsArgs::forward_list() const {
  KernelArgs args;
  args.arg(rows).arg(channels).arg(rays_per_image).arg(relu);
  in.add_to(args).arg(panel_width).arg(out);
  return args.list();
}

std::vector<KernelArg> CbnRowsArgs::backward_dx_list() const {
  KernelArgs args;
  args.arg(rows).arg(channels).arg(rays_per_image).arg(relu).arg(dout);
  in.add_to(args).arg(coef).arg(add_to_dx).arg(out);
  return args.list();
}

std::vector<KernelArg> CbnBackwardPartialArgs::list() const {
  KernelArgs args;
  args.arg(images).arg(channels).arg(rays_per_image).arg(rows_per_block).arg(parts).arg(relu).arg(dout);
  in.add_to(args).arg(partials);
  return args.list();
}

std::vector<KernelArg> CbnBackwardParamsArgs::list() const {
  return KernelArgs().arg(images).arg(channels).arg(train).arg(inv_count)
      .arg(inv_std).arg(gamma).arg(dgamma).arg(dbeta).arg(coef).list();
}

}  // namespace rayonet

#include "core/ops/gemm_args.hpp"

#include "core/ops/kernel_args.hpp"

namespace rayonet {

namespace {

// The arguments gemm_tiled and gemm_local share, in their order (one line of the
// declarations per line here).
KernelArgs product_args(const GemmProductArgs& p) {
  KernelArgs args;
  args.arg(p.m).arg(p.n).arg(p.k).arg(p.k_chunk).arg(p.splits).arg(p.alpha).arg(p.beta)
      .arg(p.a).arg(p.lda).arg(p.stride_a)
      .arg(p.b).arg(p.ldb).arg(p.b_tile_stride)
      .arg(p.stride_b)
      .arg(p.c).arg(p.ldc).arg(p.stride_c)
      .arg(p.c_split_stride).arg(p.epilogue)
      .arg(p.bias)
      .arg(p.scale)
      .arg(p.out2).arg(p.ld2).arg(p.stride2)
      .arg(p.out2_scale)
      .arg(p.out2_shift);
  return args;
}

}  // namespace

std::vector<KernelArg> GemmProductArgs::tiled_list() const {
  KernelArgs args = product_args(*this);
  args.arg(a_mask).arg(out_mask);
  return args.list();
}

std::vector<KernelArg> GemmProductArgs::local_list() const { return product_args(*this).list(); }

std::vector<KernelArg> GemmReduceArgs::list() const {
  return KernelArgs().arg(m).arg(n).arg(splits).arg(alpha).arg(beta)
      .arg(partials).arg(split_stride).arg(stride_p)
      .arg(c).arg(ldc).arg(stride_c)
      .arg(epilogue).arg(bias).list();
}

std::vector<KernelArg> GemmPackBArgs::list() const {
  return KernelArgs().arg(n).arg(k).arg(b).arg(ldb).arg(stride_b).arg(panels).arg(panel_stride).arg(stride_p).list();
}

std::vector<KernelArg> NonzeroMaskArgs::list() const {
  return KernelArgs().arg(rows).arg(cols).arg(x).arg(mask).list();
}

}  // namespace rayonet

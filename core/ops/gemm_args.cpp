#include "core/ops/gemm_args.hpp"

#include "core/ops/int_cast.hpp"

namespace rayonet {

namespace {

KernelArg int_arg(std::int64_t v) { return kernel_arg(to_int(v)); }

// The arguments gemm_tiled and gemm_local share, in their order (one line of the
// declarations per line here).
std::vector<KernelArg> product_list(const GemmProductArgs& p) {
  return {int_arg(p.m), int_arg(p.n), int_arg(p.k), int_arg(p.k_chunk), int_arg(p.splits),
          kernel_arg(p.alpha), kernel_arg(p.beta),
          kernel_arg(p.a), int_arg(p.a_off), int_arg(p.lda), int_arg(p.stride_a),
          kernel_arg(p.b), int_arg(p.b_off), int_arg(p.ldb), int_arg(p.b_tile_stride),
          int_arg(p.stride_b),
          kernel_arg(p.c), int_arg(p.c_off), int_arg(p.ldc), int_arg(p.stride_c),
          int_arg(p.c_split_stride),
          kernel_arg(p.bias), int_arg(p.bias_off),
          kernel_arg(p.scale), int_arg(p.scale_off),
          kernel_arg(p.out2), int_arg(p.out2_off), int_arg(p.ld2), int_arg(p.stride2),
          kernel_arg(p.out2_scale), int_arg(p.out2_scale_off),
          kernel_arg(p.out2_shift), int_arg(p.out2_shift_off)};
}

}  // namespace

std::vector<KernelArg> GemmProductArgs::tiled_list() const {
  std::vector<KernelArg> list = product_list(*this);
  list.insert(list.end(), {kernel_arg(a_mask), int_arg(a_mask_off),
                           kernel_arg(out_mask), int_arg(out_mask_off)});
  return list;
}

std::vector<KernelArg> GemmProductArgs::local_list() const { return product_list(*this); }

std::vector<KernelArg> GemmReduceArgs::list() const {
  return {int_arg(m), int_arg(n), int_arg(splits), kernel_arg(alpha), kernel_arg(beta),
          kernel_arg(partials), int_arg(split_stride), int_arg(stride_p),
          kernel_arg(c), int_arg(c_off), int_arg(ldc), int_arg(stride_c),
          kernel_arg(bias), int_arg(bias_off)};
}

std::vector<KernelArg> GemmPackBArgs::list() const {
  return {int_arg(n), int_arg(k), kernel_arg(b), int_arg(b_off), int_arg(ldb),
          int_arg(stride_b), kernel_arg(panels), int_arg(panel_stride), int_arg(stride_p)};
}

std::vector<KernelArg> NonzeroMaskArgs::list() const {
  return {int_arg(rows), int_arg(cols), kernel_arg(x), int_arg(x_off),
          kernel_arg(mask), int_arg(mask_off)};
}

}  // namespace rayonet

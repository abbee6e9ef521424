// The arguments of the kernels of kernels/cbn.cl, by name. Each list() writes them in the
// order the kernel declares them, the one place that order is written on the host (as
// core/ops/gemm_args.hpp does for the GEMM); offsets are in elements of their buffers' blocks.
#pragma once

#include <cstdint>
#include <vector>

#include "core/ops/batchnorm_args.hpp"
#include "runtime/kernel_arg.hpp"

namespace rayonet {

// cbn_forward and cbn_backward_dx: the rows rays x channels of x, normalised with the saved
// statistics and each image's gamma and beta (rays_per_image rays per image).
struct CbnRowsArgs {
  std::int64_t rows = 0, channels = 0, rays_per_image = 0;
  bool relu = false;
  Operand<float> dout;  // cbn_backward_dx only
  NormalizedOperands in;
  Operand<float> coef;  // cbn_backward_dx only
  std::int64_t panel_width = 0;  // cbn_forward only: out in a GEMM's op(B) panels of this width
  bool add_to_dx = false;  // cbn_backward_dx only: out += the gradient
  Operand<float> out;  // cbn_forward's output, cbn_backward_dx's dx

  std::vector<KernelArg> forward_list() const;      // cbn_forward's arguments
  std::vector<KernelArg> backward_dx_list() const;  // cbn_backward_dx's
};

// cbn_backward_partial: per image, channel and block of rows_per_block rays, the partial sums
// of dbeta and of g * (x - mean).
struct CbnBackwardPartialArgs {
  std::int64_t images = 0, channels = 0, rays_per_image = 0, rows_per_block = 0, parts = 0;
  bool relu = false;
  Operand<float> dout;
  NormalizedOperands in;
  Operand<float> partials;

  std::vector<KernelArg> list() const;
};

// cbn_backward_params: dgamma from its sums, and the two per-channel coefficients of dx.
struct CbnBackwardParamsArgs {
  std::int64_t images = 0, channels = 0;
  bool train = false;
  float inv_count = 1.0f;
  Operand<float> inv_std, gamma, dgamma, dbeta, coef;

  std::vector<KernelArg> list() const;
};

}  // namespace rayonet

// The arguments of the kernels of kernels/cbn.cl, by name. Each list() writes them in the
// order the kernel declares them, the one place that order is written on the host (as
// core/ops/gemm_args.hpp does for the GEMM); offsets are in elements of their buffers' blocks.
#pragma once

#include <cstdint>
#include <vector>

#include "runtime/buffer.hpp"
#include "runtime/kernel_arg.hpp"

namespace rayonet {

// cbn_forward and cbn_backward_dx: the rows rays x channels of x, normalised with the saved
// statistics and each image's gamma and beta (rays_per_image rays per image).
struct CbnRowsArgs {
  std::int64_t rows = 0, channels = 0, rays_per_image = 0;
  bool relu = false;
  Buffer<float> dout;  // cbn_backward_dx only
  std::int64_t dout_off = 0;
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
  Buffer<float> coef;  // cbn_backward_dx only
  std::int64_t coef_off = 0;
  Buffer<float> out;  // cbn_forward's output, cbn_backward_dx's dx
  std::int64_t out_off = 0;

  std::vector<KernelArg> forward_list() const;      // cbn_forward's arguments
  std::vector<KernelArg> backward_dx_list() const;  // cbn_backward_dx's
};

// cbn_backward_partial: per image, channel and block of rows_per_block rays, the partial sums
// of dbeta and of g * (x - mean).
struct CbnBackwardPartialArgs {
  std::int64_t images = 0, channels = 0, rays_per_image = 0, rows_per_block = 0, parts = 0;
  bool relu = false;
  Buffer<float> dout;
  std::int64_t dout_off = 0;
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
  Buffer<float> partials;
  std::int64_t partials_off = 0;

  std::vector<KernelArg> list() const;
};

// cbn_backward_params: dgamma from its sums, and the two per-channel coefficients of dx.
struct CbnBackwardParamsArgs {
  std::int64_t images = 0, channels = 0;
  bool train = false;
  float inv_count = 1.0f;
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

}  // namespace rayonet

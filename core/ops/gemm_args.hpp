// The arguments of the kernels of kernels/gemm.cl and kernels/gemm_local.cl, by name. Each
// list() writes them in the order the kernel declares them, the one place that order is
// written on the host; integers are narrowed to the kernels' int with a check (int_cast.hpp).
// A buffer left empty is passed as a null cl_mem: the kernel's epilogue bits then never read it.
#pragma once

#include <cstdint>
#include <vector>

#include "runtime/buffer.hpp"
#include "runtime/kernel_arg.hpp"

namespace rayonet {

// gemm_tiled and gemm_local: alpha * op(A) op(B) (+ beta * C, epilogue) for rows [0, m) and
// columns [0, n) of `splits` chunks of k_chunk values of K per batch. Every offset is in
// elements of its buffer's whole memory block.
struct GemmProductArgs {
  std::int64_t m = 0, n = 0, k = 0, k_chunk = 0, splits = 1;
  float alpha = 1.0f, beta = 0.0f;
  Operand<float> a;
  std::int64_t lda = 0, stride_a = 0;
  Operand<float> b;  // op(B) as K rows of whole tiles (gemm.cl's first comment)
  std::int64_t ldb = 0, b_tile_stride = 0, stride_b = 0;
  Operand<float> c;
  std::int64_t ldc = 0, stride_c = 0, c_split_stride = 0;
  int epilogue = 0;  // GEMM_EPILOGUE_* bits (kernels/gemm_epilogue.h): which operands below are read
  Operand<float> bias, scale, out2;
  std::int64_t ld2 = 0, stride2 = 0;
  Operand<float> out2_scale, out2_shift;
  Operand<std::uint32_t> a_mask, out_mask;  // gemm_tiled only

  std::vector<KernelArg> tiled_list() const;  // gemm_tiled's arguments
  std::vector<KernelArg> local_list() const;  // gemm_local's: the same less the two masks
};

// gemm_reduce: C = epilogue(alpha * the sum of `splits` partial products in P + beta * C).
struct GemmReduceArgs {
  std::int64_t m = 0, n = 0, splits = 0;
  float alpha = 1.0f, beta = 0.0f;
  Buffer<float> partials;
  std::int64_t split_stride = 0, stride_p = 0;
  Operand<float> c;
  std::int64_t ldc = 0, stride_c = 0;
  int epilogue = 0;  // GEMM_EPILOGUE_BIAS and _RELU bits
  Operand<float> bias;

  std::vector<KernelArg> list() const;
};

// gemm_pack_b: op(B) of every batch copied into panels.
struct GemmPackBArgs {
  std::int64_t n = 0, k = 0;
  Operand<float> b;
  std::int64_t ldb = 0, stride_b = 0;
  Buffer<float> panels;
  std::int64_t panel_stride = 0, stride_p = 0;

  std::vector<KernelArg> list() const;
};

// nonzero_mask: the NonzeroMask of a row-major [rows, cols] matrix.
struct NonzeroMaskArgs {
  std::int64_t rows = 0, cols = 0;
  Operand<float> x;
  Operand<std::uint32_t> mask;

  std::vector<KernelArg> list() const;
};

}  // namespace rayonet

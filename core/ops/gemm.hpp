// GEMM: C = epilogue(alpha * op(A) * op(B) + beta * C), op in {N, T}, row-major.
// The epilogue adds an optional per-column bias (length N) and applies an optional ReLU.
#pragma once

#include "core/tensor.hpp"

namespace rayonet {

enum class Transpose { No, Yes };

struct GemmEpilogue {
  const Tensor* bias = nullptr;  // [N], added to every row of C
  bool relu = false;
};

// A row-major matrix inside a buffer: element (r, c) is element offset + r * ld + c of the
// view *buffer (so a sliced buffer's own offset is added on top).
struct MatrixRef {
  const Buffer<float>* buffer = nullptr;
  std::int64_t offset = 0;  // in floats
  std::int64_t ld = 0;      // leading dimension (row stride) in floats
};

struct GemmShape {
  std::int64_t m = 0, n = 0, k = 0;
  Transpose trans_a = Transpose::No, trans_b = Transpose::No;
  float alpha = 1.0f, beta = 0.0f;
};

// Tensor form: A is [M, K] (or [K, M] when trans_a), B is [K, N] (or [N, K] when trans_b),
// C is [M, N]. Throws Error on mismatched shapes, before anything is enqueued.
void gemm(Context& ctx, Transpose trans_a, Transpose trans_b, float alpha, const Tensor& a, const Tensor& b, float beta,
          Tensor& c, const GemmEpilogue& epilogue = {});

// Strided form for views inside larger buffers (leading dimensions may exceed the widths).
void gemm(Context& ctx, const GemmShape& shape, const MatrixRef& a, const MatrixRef& b, const MatrixRef& c,
          const GemmEpilogue& epilogue = {});

// Batched form: matrix i of A, B and C starts stride_* floats after matrix i - 1.
void gemm_strided_batched(Context& ctx, const GemmShape& shape, const MatrixRef& a, std::int64_t stride_a,
                          const MatrixRef& b, std::int64_t stride_b, const MatrixRef& c, std::int64_t stride_c,
                          std::int64_t batch, const GemmEpilogue& epilogue = {});

}  // namespace rayonet

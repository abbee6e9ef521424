// GEMM: C = epilogue(alpha * op(A) * op(B) + beta * C), op in {N, T}, row-major.
// The epilogue scales the product per column, adds a per-column bias and applies a ReLU, each
// optional, and can store a second, per-column affine + ReLU of the result (an eval-mode
// batch norm + ReLU of the next layer, fused).
#pragma once

#include "core/tensor.hpp"
#include "kernels/gemm_mask_layout.h"

namespace rayonet {

enum class Transpose { No, Yes };

// Which blocks of a row-major [rows, cols] matrix hold a nonzero, as the GEMM that wrote the
// matrix found them: bit j of word r * words_per_row_tile() + w is set when one of rows
// [8r, 8r + 8) has a nonzero in column 32w + j (the layout kernels/gemm_mask_layout.h defines
// for host and kernels). A GEMM that reads the matrix as A with its mask skips every k at
// which all rows of its 8-row tile are zero (exact for a finite B: those terms add zero;
// checkpoints are checked finite on load), which ReLU activations make common.
struct NonzeroMask {
  static constexpr std::int64_t kRowTile = GEMM_MASK_ROWS, kColumnsPerWord = GEMM_MASK_WORD_COLUMNS;
  Buffer<std::uint32_t> words;
  std::int64_t rows = 0, cols = 0;

  static NonzeroMask for_matrix(Context& ctx, std::int64_t rows, std::int64_t cols);
  // The share of the matrix's entries that lie in set blocks (read back: for statistics).
  double set_fraction(Context& ctx) const;
  std::int64_t words_per_row_tile() const { return GEMM_MASK_WORDS(cols); }
  std::int64_t row_tiles() const { return (rows + kRowTile - 1) / kRowTile; }
};

struct GemmEpilogue {
  const Tensor* scale = nullptr;  // [N]: alpha * op(A) op(B) times scale[n], before beta * C
  const Tensor* bias = nullptr;   // [N], added to every row of C
  const Tensor* row_bias = nullptr;  // [M], added to every column of row m of C (not with bias)
  bool relu = false;
  bool sigmoid = false;  // stores 1 / (1 + exp(-v)) of the result v (after the ReLU, if any)
  // out2 = relu(out2_scale[n] * C + out2_shift[n]) of C's final value, into a contiguous
  // [M, N] matrix per batch (batch i at i * M * N). All three given, or none.
  Tensor* out2 = nullptr;
  const Tensor* out2_scale = nullptr;  // [N]
  const Tensor* out2_shift = nullptr;  // [N]
  // Filled with the NonzeroMask of out2 when given, else of C ([M, N], one matrix, no split K).
  NonzeroMask* mask = nullptr;
};

// op(B) copied once into the panels the GEMM kernel reads, for a matrix many products share
// (eval-mode weights): gemm() with it skips the copy each call otherwise makes.
struct PackedB {
  Buffer<float> panels;
  std::int64_t k = 0, n = 0;  // op(B) is K x N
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

// A GEMM program's compile-time variant (the -D options of kernels/gemm.cl and gemm_local.cl):
// what shapes the product's inner loop, that is the transposes, whether A's nonzero mask is
// read, and the float16 vectors of a tile's width (1 when N fits one, else 2). The epilogue is
// a runtime argument of the kernels (kernels/gemm_epilogue.h), so one program serves every
// epilogue of a variant. The entry points below compile from it, and core/model/
// network_programs lists the network's variants to prebuild.
struct GemmVariant {
  bool a_mask = false, trans_a = false, trans_b = false;
  int vecs = 2;
};

// The program that runs the product for `v` on a device of `profile`: gemm_local.cl with the
// profile's tiles where the profile asks for it and no mask is read or written (`writes_mask`:
// the epilogue stores a NonzeroMask; gemm_local's tiles are not the masks' 8-row tiles), else
// gemm.cl, gemm_tiled_program(profile, v).
ProgramRequest gemm_product_program(const DeviceProfile& profile, const GemmVariant& v, bool writes_mask);
// gemm.cl compiled for `v` and the profile's gemm_pass_rows: its packing, split-K sum and
// mask kernels (and the product's where gemm_product_program gives gemm.cl).
ProgramRequest gemm_tiled_program(const DeviceProfile& profile, const GemmVariant& v);

// Tensor form: A is [M, K] (or [K, M] when trans_a), B is [K, N] (or [N, K] when trans_b),
// C is [M, N]. a_mask, when given, is the NonzeroMask of A (not transposed), whose zero
// blocks the product skips. Throws Error on mismatched shapes, before anything is enqueued.
void gemm(Context& ctx, Transpose trans_a, Transpose trans_b, float alpha, const Tensor& a, const Tensor& b, float beta,
          Tensor& c, const GemmEpilogue& epilogue = {}, const NonzeroMask* a_mask = nullptr);

// The NonzeroMask of a row-major matrix written by something other than a GEMM (a batch norm
// + ReLU, say), in one pass over it.
NonzeroMask nonzero_mask(Context& ctx, const Tensor& matrix);

PackedB gemm_pack_b(Context& ctx, Transpose trans_b, const Tensor& b);

// C = P[0] + P[1] + ... + P[count - 1] + beta * C, the `count` [M, N] matrices P[s] stored one
// after another from the start of `partials`, added in that order (bitwise reproducible): the
// second pass of a product whose terms were computed as a batch of partial products.
void gemm_sum_partials(Context& ctx, const Buffer<float>& partials, std::int64_t count, std::int64_t m,
                       std::int64_t n, float beta, const MatrixRef& c);

// The panels the GEMM kernel reads op(B) (K x N) as: ceil(N / width) panels of K rows of
// `width` floats, column j of op(B) at panel j / width, lane j % width, zero past N. A
// producer that can write B this way (im2col) saves the copy into it.
struct PanelLayout {
  std::int64_t width = 0, panels = 0;
  std::int64_t panel_stride = 0;  // floats per panel: K * width
  std::int64_t floats() const { return panels * panel_stride; }
};
PanelLayout gemm_panel_layout(std::int64_t k, std::int64_t n);

// How a [K, N] matrix a product reads as op(B) is stored: row-major, or already in
// gemm_panel_layout(K, N) by its producer, which saves the product the packing.
enum class MatrixLayout { RowMajor, GemmPanels };

// gemm_strided_batched with op(B) of matrix i already in gemm_panel_layout(K, N), starting
// at b_offset + i * stride_b floats of `panels`.
void gemm_strided_batched_panels(Context& ctx, const GemmShape& shape, const MatrixRef& a, std::int64_t stride_a,
                                 const Buffer<float>& panels, std::int64_t b_offset, std::int64_t stride_b,
                                 const MatrixRef& c, std::int64_t stride_c, std::int64_t batch,
                                 const GemmEpilogue& epilogue = {});
// The tensor form with a packed op(B); a_mask, when given, is the NonzeroMask of A ([M, K],
// not transposed), whose zero blocks the product then skips.
void gemm(Context& ctx, Transpose trans_a, float alpha, const Tensor& a, const PackedB& b, float beta, Tensor& c,
          const GemmEpilogue& epilogue = {}, const NonzeroMask* a_mask = nullptr);

// Strided form for views inside larger buffers (leading dimensions may exceed the widths).
void gemm(Context& ctx, const GemmShape& shape, const MatrixRef& a, const MatrixRef& b, const MatrixRef& c,
          const GemmEpilogue& epilogue = {});

// Batched form: matrix i of A, B and C starts stride_* floats after matrix i - 1. An a_mask
// needs batch 1.
void gemm_strided_batched(Context& ctx, const GemmShape& shape, const MatrixRef& a, std::int64_t stride_a,
                          const MatrixRef& b, std::int64_t stride_b, const MatrixRef& c, std::int64_t stride_c,
                          std::int64_t batch, const GemmEpilogue& epilogue = {}, const NonzeroMask* a_mask = nullptr);

}  // namespace rayonet

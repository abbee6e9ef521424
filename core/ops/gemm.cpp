#include "core/ops/gemm.hpp"

#include <algorithm>
#include <climits>
#include <initializer_list>
#include <string>

namespace rayonet {

namespace {

void check_ref(const MatrixRef& r, const char* name, std::int64_t rows, std::int64_t cols, std::int64_t stride,
               std::int64_t batch) {
  if (!r.buffer) throw Error(std::string("gemm: matrix ") + name + " has no buffer");
  if (r.ld < cols) throw Error(std::string("gemm: leading dimension of ") + name + " (" + std::to_string(r.ld) +
                               ") is smaller than its width " + std::to_string(cols));
  if (r.offset < 0 || stride < 0) throw Error(std::string("gemm: negative offset or stride for ") + name);
  const std::int64_t last = r.offset + (batch - 1) * stride + (rows - 1) * r.ld + cols;
  if (rows > 0 && cols > 0 && last > static_cast<std::int64_t>(r.buffer->size()))
    throw Error(std::string("gemm: matrix ") + name + " (" + std::to_string(rows) + " x " + std::to_string(cols) +
                ", ld " + std::to_string(r.ld) + ") runs past the end of its buffer of " +
                std::to_string(r.buffer->size()) + " floats");
  // Kernels index with int.
  if (static_cast<std::int64_t>(r.buffer->offset()) + last > INT_MAX)
    throw Error(std::string("gemm: matrix ") + name + " reaches past element 2^31 of its memory block");
}

// gemm_tiled computes a kTileM x (16 * vecs) tile of C per work-item; vecs is 2 unless N
// fits one float16. Groups of kGroupX work-items share their rows of A, which stay in L1.
constexpr int kTileM = 8;
constexpr int kGroupX = 8;
// Split K when there are fewer tiles than this (both cores need many tiles to share) and
// K is long; each split covers about kSplitChunk values of K, and there are at most
// kMaxSplits (the partial sums take splits * M * N floats per batch).
constexpr std::int64_t kSplitMaxTiles = 1024;
constexpr std::int64_t kSplitMinK = 4096;
constexpr std::int64_t kSplitChunk = 1024;
constexpr std::int64_t kMaxSplits = 64;
// B is packed into panels when transposed, when N is no multiple of the tile width, and
// when it is small enough that the copy is cheap: panels read 32 contiguous floats per k,
// where rows of B a power of two apart land in few cache sets (NN 65536x256x256: ~7% faster).
constexpr std::int64_t kPackMaxFloats = std::int64_t{1} << 20;

std::string options(const GemmShape& s, const GemmEpilogue& e, int vecs) {
  return "-DTRANS_A=" + std::to_string(s.trans_a == Transpose::Yes) + " -DTRANS_B=" +
         std::to_string(s.trans_b == Transpose::Yes) + " -DHAS_BIAS=" + std::to_string(e.bias != nullptr) +
         " -DRELU=" + std::to_string(e.relu) + " -DTM=" + std::to_string(kTileM) + " -DTNV=" + std::to_string(vecs);
}

std::int64_t ceil_div(std::int64_t a, std::int64_t b) { return (a + b - 1) / b; }

}  // namespace

void gemm_strided_batched(Context& ctx, const GemmShape& s, const MatrixRef& a, std::int64_t stride_a,
                          const MatrixRef& b, std::int64_t stride_b, const MatrixRef& c, std::int64_t stride_c,
                          std::int64_t batch, const GemmEpilogue& e) {
  if (s.m <= 0 || s.n <= 0 || s.k < 0 || batch <= 0)
    throw Error("gemm: empty problem (M=" + std::to_string(s.m) + ", N=" + std::to_string(s.n) +
                ", K=" + std::to_string(s.k) + ", batch=" + std::to_string(batch) + ")");
  const bool ta = s.trans_a == Transpose::Yes, tb = s.trans_b == Transpose::Yes;
  check_ref(a, "A", ta ? s.k : s.m, ta ? s.m : s.k, stride_a, batch);
  check_ref(b, "B", tb ? s.n : s.k, tb ? s.k : s.n, stride_b, batch);
  check_ref(c, "C", s.m, s.n, stride_c, batch);
  if (e.bias && e.bias->numel() != s.n)
    throw Error("gemm: bias has " + std::to_string(e.bias->numel()) + " values, expected N=" + std::to_string(s.n));

  const int vecs = s.n <= 16 ? 1 : 2;
  const std::int64_t tile_n = 16 * vecs, panels = ceil_div(s.n, tile_n), row_tiles = ceil_div(s.m, kTileM);
  const auto i = [](std::int64_t v) { return static_cast<int>(v); };
  const auto z = [](std::int64_t v) { return static_cast<std::size_t>(v); };
  // Kernels address the whole block, so views add their buffer's own offset.
  const std::int64_t a_off = static_cast<std::int64_t>(a.buffer->offset()) + a.offset;
  const std::int64_t c_off = static_cast<std::int64_t>(c.buffer->offset()) + c.offset;

  // Temporaries (packed B, partial sums) return to the allocator when this function
  // returns; the in-order queue runs their next user after the kernels enqueued here.
  // gemm_tiled reads op(B) as K rows of whole tiles: panels of tile_n columns (zero-padded
  // past N) copied by gemm_pack_b, or the caller's B when it is large, not transposed and
  // of whole tiles.
  Buffer<float> b_buf = *b.buffer;
  std::int64_t b_off = static_cast<std::int64_t>(b.buffer->offset()) + b.offset, ldb = b.ld, b_tile_stride = tile_n,
               b_stride = stride_b;
  if (tb || s.n % tile_n != 0 || s.k * s.n <= kPackMaxFloats) {
    const std::int64_t panel_stride = s.k * tile_n, stride_p = panels * panel_stride;
    if (batch * stride_p > INT_MAX) throw Error("gemm: packed B would have more than 2^31 floats");
    b_buf = ctx.alloc<float>(z(std::max<std::int64_t>(1, batch * stride_p)));
    cl_kernel pack = ctx.kernel("gemm.cl", "gemm_pack_b", options(s, e, vecs));
    ctx.launch(pack, {z(panels * tile_n), z(s.k), z(batch)}, {z(tile_n), 1, 1}, i(s.n), i(s.k), *b.buffer, i(b_off),
               i(b.ld), i(stride_b), b_buf, i(panel_stride), i(stride_p));
    b_off = 0;
    ldb = tile_n;
    b_tile_stride = panel_stride;
    b_stride = stride_p;
  }

  std::int64_t splits = 1, k_chunk = std::max<std::int64_t>(1, s.k);
  if (s.k >= kSplitMinK && panels * row_tiles * batch < kSplitMaxTiles) {
    splits = std::min(ceil_div(s.k, kSplitChunk), kMaxSplits);
    k_chunk = ceil_div(s.k, splits);
    splits = ceil_div(s.k, k_chunk);  // no empty last split
  }

  const Buffer<float> no_bias;
  const Buffer<float>& bias = e.bias ? e.bias->buffer() : no_bias;
  const int bias_off = e.bias ? e.bias->offset() : 0;
  const std::initializer_list<std::size_t> global = {z(panels), z(row_tiles), z(batch * splits)};
  if (splits == 1) {
    cl_kernel k = ctx.kernel("gemm.cl", "gemm_tiled", options(s, e, vecs));
    ctx.launch(k, global, {kGroupX, 1, 1}, i(s.m), i(s.n), i(s.k), i(k_chunk), 1, s.alpha, s.beta, *a.buffer, i(a_off),
               i(a.ld), i(stride_a), b_buf, i(b_off), i(ldb), i(b_tile_stride), i(b_stride), *c.buffer, i(c_off),
               i(c.ld), i(stride_c), 0, bias, bias_off);
    return;
  }
  // Split K: raw partial sums per split (alpha 1, beta 0, no epilogue), then an ordered sum.
  const std::int64_t split_stride = s.m * s.n, stride_p = splits * split_stride;
  Buffer<float> partial = ctx.alloc<float>(z(batch * stride_p));
  cl_kernel k = ctx.kernel("gemm.cl", "gemm_tiled", options(s, {}, vecs));
  ctx.launch(k, global, {kGroupX, 1, 1}, i(s.m), i(s.n), i(s.k), i(k_chunk), i(splits), 1.0f, 0.0f, *a.buffer,
             i(a_off), i(a.ld), i(stride_a), b_buf, i(b_off), i(ldb), i(b_tile_stride), i(b_stride), partial, 0,
             i(s.n), i(stride_p), i(split_stride), no_bias, 0);
  cl_kernel reduce = ctx.kernel("gemm.cl", "gemm_reduce", options(s, e, vecs));
  ctx.launch(reduce, {z(ceil_div(s.n, 16)), z(s.m), z(batch)}, {kGroupX, 1, 1}, i(s.m), i(s.n), i(splits), s.alpha,
             s.beta, partial, i(split_stride), i(stride_p), *c.buffer, i(c_off), i(c.ld), i(stride_c), bias, bias_off);
}

void gemm(Context& ctx, const GemmShape& shape, const MatrixRef& a, const MatrixRef& b, const MatrixRef& c,
          const GemmEpilogue& epilogue) {
  gemm_strided_batched(ctx, shape, a, 0, b, 0, c, 0, 1, epilogue);
}

void gemm(Context& ctx, Transpose trans_a, Transpose trans_b, float alpha, const Tensor& a, const Tensor& b, float beta,
          Tensor& c, const GemmEpilogue& epilogue) {
  if (a.rank() != 2 || b.rank() != 2 || c.rank() != 2)
    throw Error("gemm: A, B and C must be matrices, got " + shape_string(a.shape()) + ", " + shape_string(b.shape()) +
                ", " + shape_string(c.shape()));
  const bool ta = trans_a == Transpose::Yes, tb = trans_b == Transpose::Yes;
  GemmShape s;
  s.m = ta ? a.dim(1) : a.dim(0);
  s.k = ta ? a.dim(0) : a.dim(1);
  s.n = tb ? b.dim(0) : b.dim(1);
  const std::int64_t kb = tb ? b.dim(1) : b.dim(0);
  if (kb != s.k || c.dim(0) != s.m || c.dim(1) != s.n)
    throw Error("gemm: shapes do not match: op(A) is " + std::to_string(s.m) + " x " + std::to_string(s.k) +
                ", op(B) is " + std::to_string(kb) + " x " + std::to_string(s.n) + ", C is " + shape_string(c.shape()));
  s.trans_a = trans_a;
  s.trans_b = trans_b;
  s.alpha = alpha;
  s.beta = beta;
  gemm(ctx, s, {&a.buffer(), 0, a.dim(1)}, {&b.buffer(), 0, b.dim(1)}, {&c.buffer(), 0, c.dim(1)}, epilogue);
}

}  // namespace rayonet

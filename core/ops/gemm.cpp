#include "core/ops/gemm.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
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
}

// Tile of C per work-item in gemm_tiled (TM rows, kTileN = 16 * TNV columns).
constexpr int kTileM = 8;
constexpr int kTileVecs = 2;
constexpr int kTileN = 16 * kTileVecs;

struct Tuning {
  int tm = kTileM, tnv = kTileVecs, lx = 1, k_chunk = 1024, split_max_tiles = 1024, split_min_k = 4096;
  bool pack = false;
};

Tuning tuning() {
  Tuning t;
  if (const char* env = std::getenv("RAYONET_GEMM_TUNE")) {
    int pack = 0;
    std::sscanf(env, "%d,%d,%d,%d,%d,%d,%d", &t.tm, &t.tnv, &t.lx, &t.k_chunk, &t.split_max_tiles, &t.split_min_k,
                &pack);
    t.pack = pack;
  }
  return t;
}

std::string options(const GemmShape& s, const GemmEpilogue& e, const Tuning& t) {
  return "-DTRANS_A=" + std::to_string(s.trans_a == Transpose::Yes) + " -DTRANS_B=" +
         std::to_string(s.trans_b == Transpose::Yes) + " -DHAS_BIAS=" + std::to_string(e.bias != nullptr) +
         " -DRELU=" + std::to_string(e.relu) + " -DTM=" + std::to_string(t.tm) + " -DTNV=" + std::to_string(t.tnv);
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

  const Tuning t = tuning();
  const int tile_n = 16 * t.tnv;
  const auto i = [](std::int64_t v) { return static_cast<int>(v); };
  const std::int64_t panels = ceil_div(s.n, tile_n), row_tiles = ceil_div(s.m, t.tm);

  // op(B) as K x N rows: the caller's B when it already is one and whole tiles fit.
  Buffer<float> b_buf = *b.buffer;
  std::int64_t b_off = b.offset, ldb = b.ld, b_tile_stride = tile_n, b_stride = stride_b;
  if (tb || s.n % tile_n != 0 || t.pack) {
    const std::int64_t panel_stride = s.k * tile_n, stride_p = panels * panel_stride;
    b_buf = ctx.alloc<float>(static_cast<std::size_t>(std::max<std::int64_t>(1, batch * stride_p)));
    cl_kernel pack = ctx.kernel("gemm.cl", "gemm_pack_b", options(s, e, t));
    ctx.launch(pack, {static_cast<size_t>(panels * tile_n), static_cast<size_t>(s.k), static_cast<size_t>(batch)},
               {static_cast<size_t>(tile_n), 1, 1}, i(s.n), i(s.k), *b.buffer, i(b.offset), i(b.ld), i(stride_b),
               b_buf, i(panel_stride), i(stride_p));
    b_off = 0;
    ldb = tile_n;
    b_tile_stride = panel_stride;
    b_stride = stride_p;
  }

  // Few tiles and a long K: split K so both cores get work and each chunk stays in cache.
  std::int64_t splits = 1, k_chunk = std::max<std::int64_t>(1, s.k);
  if (s.k >= t.split_min_k && panels * row_tiles * batch < t.split_max_tiles) {
    k_chunk = t.k_chunk;
    splits = ceil_div(s.k, k_chunk);
  }

  const Buffer<float> no_bias;
  const std::size_t gx = static_cast<size_t>(panels), gy = static_cast<size_t>(row_tiles),
                    gz = static_cast<size_t>(batch * splits), lx = static_cast<size_t>(t.lx);
  if (splits == 1) {
    cl_kernel k = ctx.kernel("gemm.cl", "gemm_tiled", options(s, e, t));
    ctx.launch(k, {gx, gy, gz}, {lx, 1, 1}, i(s.m), i(s.n), i(s.k), i(k_chunk), 1, s.alpha, s.beta, *a.buffer,
               i(a.offset), i(a.ld), i(stride_a), b_buf, i(b_off), i(ldb), i(b_tile_stride), i(b_stride), *c.buffer,
               i(c.offset), i(c.ld), i(stride_c), 0, e.bias ? e.bias->buffer() : no_bias, e.bias ? e.bias->offset() : 0);
    return;
  }
  const std::int64_t split_stride = s.m * s.n, stride_p = splits * split_stride;
  Buffer<float> partial = ctx.alloc<float>(static_cast<std::size_t>(batch * stride_p));
  cl_kernel k = ctx.kernel("gemm.cl", "gemm_tiled", options(s, {}, t));
  ctx.launch(k, {gx, gy, gz}, {lx, 1, 1}, i(s.m), i(s.n), i(s.k), i(k_chunk), i(splits), 1.0f, 0.0f, *a.buffer,
             i(a.offset), i(a.ld), i(stride_a), b_buf, i(b_off), i(ldb), i(b_tile_stride), i(b_stride), partial, 0,
             i(s.n), i(stride_p), i(split_stride), no_bias, 0);
  cl_kernel reduce = ctx.kernel("gemm.cl", "gemm_reduce", options(s, e, t));
  ctx.launch(reduce, {static_cast<size_t>(s.n), static_cast<size_t>(s.m), static_cast<size_t>(batch)}, {16, 1, 1},
             i(s.m), i(s.n), i(splits), s.alpha, s.beta, partial, i(split_stride), i(stride_p), *c.buffer,
             i(c.offset), i(c.ld), i(stride_c), e.bias ? e.bias->buffer() : no_bias, e.bias ? e.bias->offset() : 0);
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
  gemm(ctx, s, {&a.buffer(), a.offset(), a.dim(1)}, {&b.buffer(), b.offset(), b.dim(1)},
       {&c.buffer(), c.offset(), c.dim(1)}, epilogue);
}

}  // namespace rayonet

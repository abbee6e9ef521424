#include "core/ops/gemm.hpp"

#include <algorithm>
#include <climits>
#include <initializer_list>
#include <string>
#include <vector>

#include "core/ops/gemm_args.hpp"
#include "core/ops/int_cast.hpp"
#include "core/ops/kernel_args.hpp"
#include "kernels/gemm_epilogue.h"
#include "runtime/kernel_launch.hpp"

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
// fits one float16. Groups of kGroup work-items share a row tile of A or a panel of op(B)
// (panel_groups).
constexpr int kTileM = 8;
constexpr int kGroup = 8;
constexpr std::int64_t kFullTileWidth = 16 * 2;  // columns of a tile at two float16 vectors (N > 16)
// A nonzero mask word covers one tile: the work-item that stores the tile writes its word,
// and a product reading A's mask skips a row tile's zero columns a word at a time.
static_assert(NonzeroMask::kRowTile == kTileM, "a mask word covers the rows of one GEMM tile");
static_assert(NonzeroMask::kColumnsPerWord == kFullTileWidth, "a mask word covers the columns of one GEMM tile");
static_assert(NonzeroMask::kColumnsPerWord == 8 * sizeof(std::uint32_t), "a mask word holds one bit per column");
static_assert(GEMM_MASK_WORDS(1) == 1 && GEMM_MASK_WORDS(kFullTileWidth) == 1 &&
                  GEMM_MASK_WORDS(kFullTileWidth + 1) == 2,
              "a row tile has one mask word per started tile of columns");
// Split K when there are fewer tiles than this (both cores need many tiles to share) and
// K is long; each split covers about kSplitChunk values of K, and there are at most
// kMaxSplits (the partial sums take splits * M * N floats per batch). A group of 8 work-items
// streams 8 panels of kSplitChunk rows (1 KiB per row), which should stay in L2: measured on
// the 2-core Xeon (PoCL), the TN 256 x 256 x 65536 weight gradient took 0.84x the time with
// 512 and 128 splits than with 1024 and 64, and 1.69x with 2048 and 32; bench model train8
// and train64 0.96x (3 interleaved rounds each).
constexpr std::int64_t kSplitMaxTiles = 1024;
constexpr std::int64_t kSplitMinK = 4096;
constexpr std::int64_t kSplitChunk = 512;
constexpr std::int64_t kMaxSplits = 128;
// B is packed into panels when transposed, when N is no multiple of the tile width, and
// when it is small enough that the copy is cheap: panels read 32 contiguous floats per k,
// where rows of B a power of two apart land in few cache sets (NN 65536x256x256: ~7% faster).
constexpr std::int64_t kPackMaxFloats = std::int64_t{1} << 20;

std::string variant_options(const GemmVariant& v) {
  const auto flag = [](const char* name, bool on) { return std::string(" -D") + name + "=" + (on ? "1" : "0"); };
  const std::string o = flag("A_MASK", v.a_mask) + flag("TRANS_A", v.trans_a) + flag("TRANS_B", v.trans_b) +
                        " -DTM=" + std::to_string(kTileM) + " -DTNV=" + std::to_string(v.vecs);
  return o.substr(1);
}

GemmVariant variant(const GemmShape& s, int vecs, bool a_mask = false) {
  GemmVariant v;
  v.a_mask = a_mask;
  v.trans_a = s.trans_a == Transpose::Yes;
  v.trans_b = s.trans_b == Transpose::Yes;
  v.vecs = vecs;
  return v;
}

// The kernels' epilogue argument for `e` (kernels/gemm_epilogue.h).
int epilogue_bits(const GemmEpilogue& e) {
  return (e.scale ? GEMM_EPILOGUE_SCALE : 0) | (e.bias ? GEMM_EPILOGUE_BIAS : 0) |
         (e.row_bias ? GEMM_EPILOGUE_ROW_BIAS : 0) | (e.relu ? GEMM_EPILOGUE_RELU : 0) |
         (e.sigmoid ? GEMM_EPILOGUE_SIGMOID : 0) | (e.out2 ? GEMM_EPILOGUE_OUT2 : 0) |
         (e.mask ? GEMM_EPILOGUE_OUT_MASK : 0);
}

// The tile and work-group sizes of kernels/gemm_local.cl.
std::string local_tile_options(const DeviceProfile& p) {
  return " -DMWG=" + std::to_string(p.gemm_mwg) + " -DNWG=" + std::to_string(p.gemm_nwg) +
         " -DKWG=" + std::to_string(p.gemm_kwg) + " -DMDIMC=" + std::to_string(p.gemm_mdimc) +
         " -DNDIMC=" + std::to_string(p.gemm_ndimc);
}

constexpr const char* kLocalTilesSource = "gemm_local.cl";

std::int64_t ceil_div(std::int64_t a, std::int64_t b) { return (a + b - 1) / b; }
int vectors_for(std::int64_t n) { return n <= 16 ? 1 : 2; }

// A matrix view as a kernel operand: kernels address the whole block, so the view adds its
// buffer's own offset.
Operand<float> matrix_operand(const MatrixRef& m) {
  return {*m.buffer, static_cast<std::int64_t>(m.buffer->offset()) + m.offset};
}

// op(B) as gemm_tiled reads it: K rows of whole tiles, either panels or the caller's B.
struct TiledB {
  Buffer<float> buffer;
  std::int64_t offset = 0, ld = 0, tile_stride = 0, stride = 0;
};

// Copies op(B) of every batch into panels of tile_n columns (zero-padded past N).
TiledB pack_panels(Context& ctx, const GemmShape& s, const MatrixRef& b, std::int64_t stride_b, std::int64_t batch) {
  const int vecs = vectors_for(s.n);
  const std::int64_t tile_n = 16 * vecs, panels = ceil_div(s.n, tile_n);
  const std::int64_t panel_stride = s.k * tile_n, stride_p = panels * panel_stride;
  if (batch * stride_p > INT_MAX) throw Error("gemm: packed B would have more than 2^31 floats");
  TiledB out{ctx.alloc<float>(to_size(std::max<std::int64_t>(1, batch * stride_p))), 0, tile_n, panel_stride,
             stride_p};
  GemmPackBArgs args;
  args.n = s.n;
  args.k = s.k;
  args.b = matrix_operand(b);
  args.ldb = b.ld;
  args.stride_b = stride_b;
  args.panels = out.buffer;
  args.panel_stride = panel_stride;
  args.stride_p = stride_p;
  cl_kernel pack = ctx.kernel("gemm.cl", "gemm_pack_b", gemm_tiled_program(ctx.profile(), variant(s, vecs)).options);
  // One work-item per 16 columns of a row of op(B).
  launch(ctx, pack, {to_size(panels * vecs), to_size(s.k), to_size(batch)}, {to_size(vecs), 8, 1}, args.list());
  return out;
}

void check_vector(const Tensor* v, const char* name, std::int64_t n) {
  if (v && v->numel() != n)
    throw Error(std::string("gemm: ") + name + " has " + std::to_string(v->numel()) + " values, expected N=" +
                std::to_string(n));
}

// The kernels' one bias operand: per column (bias) or per row (row_bias).
Operand<float> bias_operand(const GemmEpilogue& e) { return operand(e.bias ? e.bias : e.row_bias); }

void check_epilogue(const GemmEpilogue& e, std::int64_t m, std::int64_t n, std::int64_t batch) {
  check_vector(e.bias, "bias", n);
  if (e.bias && e.row_bias) throw Error("gemm: give bias or row_bias, not both");
  if (e.row_bias && e.row_bias->numel() != m)
    throw Error("gemm: row_bias has " + std::to_string(e.row_bias->numel()) + " values, expected M=" +
                std::to_string(m));
  check_vector(e.scale, "scale", n);
  if (!e.out2 != !e.out2_scale || !e.out2 != !e.out2_shift)
    throw Error("gemm: out2, out2_scale and out2_shift must be given together");
  check_vector(e.out2_scale, "out2_scale", n);
  check_vector(e.out2_shift, "out2_shift", n);
  if (e.out2 && e.out2->numel() != batch * m * n)
    throw Error("gemm: out2 has " + std::to_string(e.out2->numel()) + " values, expected " +
                std::to_string(batch * m * n));
  if (e.mask && (batch != 1 || e.mask->rows != m || e.mask->cols != n))
    throw Error("gemm: the output mask is for a " + std::to_string(e.mask->rows) + " x " +
                std::to_string(e.mask->cols) + " matrix, the product is " + std::to_string(batch) + " x " +
                std::to_string(m) + " x " + std::to_string(n));
}

void check_a_mask(const NonzeroMask* mask, const GemmShape& s, std::int64_t batch) {
  if (mask && (s.trans_a == Transpose::Yes || batch != 1 || mask->rows != s.m || mask->cols != s.k))
    throw Error("gemm: the mask of A is for a " + std::to_string(mask->rows) + " x " + std::to_string(mask->cols) +
                " matrix, A is " + (s.trans_a == Transpose::Yes ? "transposed " : "") + std::to_string(s.m) + " x " +
                std::to_string(s.k) + (batch != 1 ? " in a batch" : ""));
}

// Whether gemm_tiled's groups run along M, sharing a panel of op(B), for a product of N
// columns summing `depth` values of K per work-item (the profile's rule, device_profile.hpp).
// A group's work-items run one after another on one core, so the operand they share is read
// from memory once per group. Measured on PoCL (2-core Xeon, AVX-512): conv1 and layer1
// forward products (N = 12544 and 3136) 0.6-0.66x the time of groups along N, the
// 65536 x 256 x 256 products 0.91-0.97x; a layer3 forward (N = 196, K = 2304) was slower.
bool panel_groups(const DeviceProfile& p, std::int64_t n, std::int64_t depth) {
  const std::int64_t b_bytes = n * depth * static_cast<std::int64_t>(sizeof(float));
  return (p.gemm_panel_group_max_k > 0 && depth <= p.gemm_panel_group_max_k) ||
         (p.gemm_panel_group_min_b_kib > 0 && b_bytes > std::int64_t{p.gemm_panel_group_min_b_kib} * 1024);
}

// C = epilogue(alpha * (P[0] + P[1] + ... + P[count - 1]) + beta * C) for each of `batch`
// matrices, P[s] the contiguous [M, N] partial sums at s * M * N floats into that batch's
// count * M * N: gemm_reduce of gemm.cl built for `v`, 16 columns per work-item. The epilogue's
// bias and ReLU are the only parts it applies.
void sum_partials(Context& ctx, const GemmVariant& v, const Buffer<float>& partials, std::int64_t count,
                  std::int64_t m, std::int64_t n, float alpha, float beta, const MatrixRef& c, std::int64_t stride_c,
                  std::int64_t batch, const GemmEpilogue& e) {
  GemmReduceArgs args;
  args.m = m;
  args.n = n;
  args.splits = count;
  args.alpha = alpha;
  args.beta = beta;
  args.partials = partials;
  args.split_stride = m * n;
  args.stride_p = count * m * n;
  args.c = matrix_operand(c);
  args.ldc = c.ld;
  args.stride_c = stride_c;
  args.epilogue = epilogue_bits(e);
  args.bias = bias_operand(e);
  cl_kernel reduce = ctx.kernel("gemm.cl", "gemm_reduce", gemm_tiled_program(ctx.profile(), v).options);
  launch(ctx, reduce, {to_size(ceil_div(n, 16)), to_size(m), to_size(batch)}, {kGroup, 1, 1}, args.list());
}

// The products themselves, checked operands in, op(B) already in tiled form.
void run_tiled(Context& ctx, const GemmShape& s, const MatrixRef& a, std::int64_t stride_a, const TiledB& b,
               const MatrixRef& c, std::int64_t stride_c, std::int64_t batch, const GemmEpilogue& e,
               const NonzeroMask* a_mask = nullptr) {
  const int vecs = vectors_for(s.n);
  const std::int64_t tile_n = 16 * vecs, panels = ceil_div(s.n, tile_n), row_tiles = ceil_div(s.m, kTileM);
  const auto z = to_size;

  // The scale, second output, sigmoid and masks act on the whole sum, so they rule out split K.
  std::int64_t splits = 1, k_chunk = std::max<std::int64_t>(1, s.k);
  const bool whole_product = e.scale || e.out2 || e.mask || e.sigmoid || a_mask;
  if (s.k >= kSplitMinK && panels * row_tiles * batch < kSplitMaxTiles && !whole_product) {
    splits = std::min(ceil_div(s.k, kSplitChunk), kMaxSplits);
    k_chunk = ceil_div(s.k, splits);
    splits = ceil_div(s.k, k_chunk);  // no empty last split
  }

  GemmProductArgs args;
  args.m = s.m;
  args.n = s.n;
  args.k = s.k;
  args.k_chunk = k_chunk;
  args.a = matrix_operand(a);
  args.lda = a.ld;
  args.stride_a = stride_a;
  args.b = {b.buffer, b.offset};
  args.ldb = b.ld;
  args.b_tile_stride = b.tile_stride;
  args.stride_b = b.stride;
  args.ld2 = s.n;  // out2 is a contiguous [M, N] matrix per batch
  args.stride2 = s.m * s.n;
  if (a_mask) args.a_mask = operand(a_mask->words);
  // The product kernel: gemm_local where the profile asks for it, else gemm_tiled. gemm_local
  // has no nonzero masks (their words describe gemm_tiled's 8-row tiles), so a product that
  // reads or writes one runs gemm_tiled on every profile.
  const DeviceProfile& p = ctx.profile();
  const GemmVariant v = variant(s, vecs, a_mask != nullptr);
  const ProgramRequest program = gemm_product_program(p, v, e.mask != nullptr);
  const auto product = [&] {
    if (program.source_name == kLocalTilesSource) {
      cl_kernel k = ctx.kernel(program.source_name, "gemm_local", program.options);
      launch(ctx, k,
             {z(ceil_div(s.n, p.gemm_nwg) * p.gemm_ndimc), z(ceil_div(s.m, p.gemm_mwg) * p.gemm_mdimc),
              z(batch * args.splits)},
             {z(p.gemm_ndimc), z(p.gemm_mdimc), 1}, args.local_list());
      return;
    }
    cl_kernel k = ctx.kernel(program.source_name, "gemm_tiled", program.options);
    const bool along_m = panel_groups(p, s.n, k_chunk);
    launch(ctx, k, {z(panels), z(row_tiles), z(batch * args.splits)},
           {along_m ? 1 : std::size_t{kGroup}, along_m ? std::size_t{kGroup} : 1, 1}, args.tiled_list());
  };
  if (splits == 1) {
    args.alpha = s.alpha;
    args.beta = s.beta;
    args.c = matrix_operand(c);
    args.ldc = c.ld;
    args.stride_c = stride_c;
    // The epilogue's operands; absent ones stay empty (their epilogue bits are clear).
    args.epilogue = epilogue_bits(e);
    args.bias = bias_operand(e);
    args.scale = operand(e.scale);
    args.out2 = operand(e.out2);
    args.out2_scale = operand(e.out2_scale);
    args.out2_shift = operand(e.out2_shift);
    if (e.mask) args.out_mask = operand(e.mask->words);
    product();
    return;
  }
  // Split K: raw partial sums per split (alpha 1, beta 0, no epilogue), then an ordered sum.
  const std::int64_t split_stride = s.m * s.n, stride_p = splits * split_stride;
  Buffer<float> partial = ctx.alloc<float>(z(batch * stride_p));
  args.splits = splits;
  args.c = operand(partial);
  args.ldc = s.n;
  args.stride_c = stride_p;
  args.c_split_stride = split_stride;
  product();
  sum_partials(ctx, v, partial, splits, s.m, s.n, s.alpha, s.beta, c, stride_c, batch, e);
}

}  // namespace

ProgramRequest gemm_product_program(const DeviceProfile& p, const GemmVariant& v, bool writes_mask) {
  if (p.gemm_local == 1 && !v.a_mask && !writes_mask)
    return {kLocalTilesSource, variant_options(v) + local_tile_options(p)};
  return gemm_tiled_program(p, v);
}

ProgramRequest gemm_tiled_program(const DeviceProfile& p, const GemmVariant& v) {
  return {"gemm.cl", variant_options(v) + " -DTM_PASS=" + std::to_string(p.gemm_pass_rows)};
}

void gemm_strided_batched(Context& ctx, const GemmShape& s, const MatrixRef& a, std::int64_t stride_a,
                          const MatrixRef& b, std::int64_t stride_b, const MatrixRef& c, std::int64_t stride_c,
                          std::int64_t batch, const GemmEpilogue& e, const NonzeroMask* a_mask) {
  if (s.m <= 0 || s.n <= 0 || s.k < 0 || batch <= 0)
    throw Error("gemm: empty problem (M=" + std::to_string(s.m) + ", N=" + std::to_string(s.n) +
                ", K=" + std::to_string(s.k) + ", batch=" + std::to_string(batch) + ")");
  const bool ta = s.trans_a == Transpose::Yes, tb = s.trans_b == Transpose::Yes;
  check_ref(a, "A", ta ? s.k : s.m, ta ? s.m : s.k, stride_a, batch);
  check_ref(b, "B", tb ? s.n : s.k, tb ? s.k : s.n, stride_b, batch);
  check_ref(c, "C", s.m, s.n, stride_c, batch);
  check_epilogue(e, s.m, s.n, batch);
  check_a_mask(a_mask, s, batch);

  // gemm_tiled reads op(B) as K rows of whole tiles: panels copied by gemm_pack_b (the
  // temporary returns to the allocator when this function returns; the in-order queue runs
  // its next user after these kernels), or the caller's B when it is large, not transposed
  // and of whole tiles.
  const std::int64_t tile_n = 16 * vectors_for(s.n);
  if (tb || s.n % tile_n != 0 || s.k * s.n <= kPackMaxFloats) {
    run_tiled(ctx, s, a, stride_a, pack_panels(ctx, s, b, stride_b, batch), c, stride_c, batch, e, a_mask);
  } else {
    run_tiled(ctx, s, a, stride_a,
              TiledB{*b.buffer, static_cast<std::int64_t>(b.buffer->offset()) + b.offset, b.ld, tile_n, stride_b}, c,
              stride_c, batch, e, a_mask);
  }
}

PanelLayout gemm_panel_layout(std::int64_t k, std::int64_t n) {
  PanelLayout l;
  l.width = 16 * vectors_for(n);
  l.panels = ceil_div(n, l.width);
  l.panel_stride = k * l.width;
  return l;
}

void gemm_strided_batched_panels(Context& ctx, const GemmShape& s, const MatrixRef& a, std::int64_t stride_a,
                                 const Buffer<float>& panels, std::int64_t b_offset, std::int64_t stride_b,
                                 const MatrixRef& c, std::int64_t stride_c, std::int64_t batch, const GemmEpilogue& e) {
  if (s.m <= 0 || s.n <= 0 || s.k < 0 || batch <= 0 || s.trans_b == Transpose::Yes)
    throw Error("gemm: empty problem or transposed panels (M=" + std::to_string(s.m) + ", N=" + std::to_string(s.n) +
                ", K=" + std::to_string(s.k) + ", batch=" + std::to_string(batch) + ")");
  const bool ta = s.trans_a == Transpose::Yes;
  check_ref(a, "A", ta ? s.k : s.m, ta ? s.m : s.k, stride_a, batch);
  check_ref(c, "C", s.m, s.n, stride_c, batch);
  check_epilogue(e, s.m, s.n, batch);
  const PanelLayout l = gemm_panel_layout(s.k, s.n);
  const std::int64_t last = b_offset + (batch - 1) * stride_b + l.floats();
  if (b_offset < 0 || stride_b < 0 || last > static_cast<std::int64_t>(panels.size()) ||
      static_cast<std::int64_t>(panels.offset()) + last > INT_MAX)
    throw Error("gemm: the panels of B run past the end of their buffer of " + std::to_string(panels.size()) +
                " floats");
  run_tiled(ctx, s, a, stride_a,
            TiledB{panels, static_cast<std::int64_t>(panels.offset()) + b_offset, l.width, l.panel_stride, stride_b}, c,
            stride_c, batch, e);
}

void gemm_sum_partials(Context& ctx, const Buffer<float>& partials, std::int64_t count, std::int64_t m,
                       std::int64_t n, float beta, const MatrixRef& c) {
  if (count <= 0 || m <= 0 || n <= 0)
    throw Error("gemm_sum_partials: empty problem (" + std::to_string(count) + " partials of " + std::to_string(m) +
                " x " + std::to_string(n) + ")");
  if (count * m * n > static_cast<std::int64_t>(partials.size()) ||
      static_cast<std::int64_t>(partials.offset()) + count * m * n > INT_MAX)
    throw Error("gemm_sum_partials: " + std::to_string(count) + " partials of " + std::to_string(m) + " x " +
                std::to_string(n) + " run past the end of their buffer of " + std::to_string(partials.size()) +
                " floats");
  check_ref(c, "C", m, n, 0, 1);
  sum_partials(ctx, variant(GemmShape{}, vectors_for(n)), partials, count, m, n, 1.0f, beta, c, 0, 1, {});
}

PackedB gemm_pack_b(Context& ctx, Transpose trans_b, const Tensor& b) {
  if (b.rank() != 2 || b.empty()) throw Error("gemm_pack_b: B must be a non-empty matrix, got " + shape_string(b.shape()));
  GemmShape s;
  s.trans_b = trans_b;
  s.k = trans_b == Transpose::Yes ? b.dim(1) : b.dim(0);
  s.n = trans_b == Transpose::Yes ? b.dim(0) : b.dim(1);
  const MatrixRef ref{&b.buffer(), 0, b.dim(1)};
  check_ref(ref, "B", b.dim(0), b.dim(1), 0, 1);
  return PackedB{pack_panels(ctx, s, ref, 0, 1).buffer, s.k, s.n};
}

NonzeroMask NonzeroMask::for_matrix(Context& ctx, std::int64_t rows, std::int64_t cols) {
  if (rows < 1 || cols < 1)
    throw Error("nonzero mask: empty matrix " + std::to_string(rows) + " x " + std::to_string(cols));
  NonzeroMask m;
  m.rows = rows;
  m.cols = cols;
  m.words = ctx.alloc<std::uint32_t>(to_size(m.row_tiles() * m.words_per_row_tile()));
  return m;
}

double NonzeroMask::set_fraction(Context& ctx) const {
  std::vector<std::uint32_t> host(words.size());
  ctx.read(words, host.data());
  const std::int64_t per_tile = words_per_row_tile();
  double set = 0;
  for (std::int64_t t = 0; t < row_tiles(); ++t) {
    const std::int64_t tile_rows = std::min(kRowTile, rows - t * kRowTile);
    for (std::int64_t w = 0; w < per_tile; ++w)
      set += static_cast<double>(tile_rows) * __builtin_popcount(host[static_cast<std::size_t>(t * per_tile + w)]);
  }
  return set / (static_cast<double>(rows) * static_cast<double>(cols));
}

void gemm(Context& ctx, Transpose trans_a, float alpha, const Tensor& a, const PackedB& b, float beta, Tensor& c,
          const GemmEpilogue& e, const NonzeroMask* a_mask) {
  if (a.rank() != 2 || c.rank() != 2)
    throw Error("gemm: A and C must be matrices, got " + shape_string(a.shape()) + ", " + shape_string(c.shape()));
  GemmShape s;
  s.trans_a = trans_a;
  s.m = trans_a == Transpose::Yes ? a.dim(1) : a.dim(0);
  s.k = trans_a == Transpose::Yes ? a.dim(0) : a.dim(1);
  s.n = b.n;
  s.alpha = alpha;
  s.beta = beta;
  if (b.k != s.k || c.dim(0) != s.m || c.dim(1) != s.n)
    throw Error("gemm: shapes do not match: op(A) is " + std::to_string(s.m) + " x " + std::to_string(s.k) +
                ", packed op(B) is " + std::to_string(b.k) + " x " + std::to_string(b.n) + ", C is " +
                shape_string(c.shape()));
  if (s.m <= 0 || s.n <= 0) throw Error("gemm: empty problem");
  const MatrixRef ar{&a.buffer(), 0, a.dim(1)}, cr{&c.buffer(), 0, c.dim(1)};
  check_ref(ar, "A", a.dim(0), a.dim(1), 0, 1);
  check_ref(cr, "C", s.m, s.n, 0, 1);
  check_epilogue(e, s.m, s.n, 1);
  check_a_mask(a_mask, s, 1);
  const std::int64_t tile_n = 16 * vectors_for(s.n);
  run_tiled(ctx, s, ar, 0, TiledB{b.panels, 0, tile_n, s.k * tile_n, 0}, cr, 0, 1, e, a_mask);
}

void gemm(Context& ctx, const GemmShape& shape, const MatrixRef& a, const MatrixRef& b, const MatrixRef& c,
          const GemmEpilogue& epilogue) {
  gemm_strided_batched(ctx, shape, a, 0, b, 0, c, 0, 1, epilogue);
}

NonzeroMask nonzero_mask(Context& ctx, const Tensor& matrix) {
  if (matrix.rank() != 2) throw Error("nonzero_mask: takes a matrix, got " + shape_string(matrix.shape()));
  NonzeroMask m = NonzeroMask::for_matrix(ctx, matrix.dim(0), matrix.dim(1));
  NonzeroMaskArgs args;
  args.rows = m.rows;
  args.cols = m.cols;
  args.x = operand(matrix);
  args.mask = operand(m.words);
  // The plain variant's program (which every network builds) holds the kernel: no program of
  // its own.
  cl_kernel k = ctx.kernel("gemm.cl", "nonzero_mask", gemm_tiled_program(ctx.profile(), {}).options);
  launch(ctx, k, {to_size(m.words_per_row_tile()), to_size(m.row_tiles())}, {8, 1}, args.list());
  return m;
}

void gemm(Context& ctx, Transpose trans_a, Transpose trans_b, float alpha, const Tensor& a, const Tensor& b, float beta,
          Tensor& c, const GemmEpilogue& epilogue, const NonzeroMask* a_mask) {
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
  gemm_strided_batched(ctx, s, {&a.buffer(), 0, a.dim(1)}, 0, {&b.buffer(), 0, b.dim(1)}, 0, {&c.buffer(), 0, c.dim(1)},
                       0, 1, epilogue, a_mask);
}

}  // namespace rayonet

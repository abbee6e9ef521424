#include "core/ops/conv2d.hpp"

#include <algorithm>
#include <string>

#include "core/ops/conv2d_args.hpp"
#include "core/ops/concat.hpp"
#include "core/ops/conv2d_winograd.hpp"
#include "core/ops/gemm.hpp"
#include "core/ops/int_cast.hpp"
#include "core/ops/kernel_args.hpp"
#include "core/ops/nchw_checks.hpp"
#include "core/ops/vector_items.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

using detail::check_nchw;
using detail::check_shape;

// Work-groups: 64 work-items, as 16 x 4 along the first two dimensions of the column kernels'
// 3-D indices (output columns and rows, panels and channels, or output rows and panels), so
// that no index needs a division; col2im's are 16 input rows of a plane.
constexpr std::size_t kLocal = 64, kLocalX = 16, kLocalY = 4;
// Kernels per flip_weights work-item.
constexpr std::int64_t kFlipRun = 16;

// The most pixels of one image a weight gradient product sums (its GEMM depth): the GEMM's
// speed falls with a long depth, and many short products pay a launch each. Measured on
// the ResNet-18 shapes (CPU time per call, PoCL, 2-core EPYC): 256 against 512, 1024 and
// 2048 was 5-15% faster at layer1 and layer2 and even at conv1 (P = 12544, 49 products per
// image); products spanning several images (depth 1568 at layer3) ran at half the speed.
// A power of two, as the panel width is: im2col_rows_panels divides by both with shifts.
constexpr std::int64_t kWeightGradDepth = 256;
// The fewest blocks of kWeightGradDepth pixels per image whose weight gradient products run as
// one batch and a sum (below). Measured with `rayonet bench kernels` (2-core Xeon, 4
// interleaved rounds): conv1 (49 blocks) 0.70x the time of a product per block, layer1 (13)
// 0.86x, layer2 (4) 1.05x.
constexpr std::int64_t kBatchedBlocks = 8;
static_assert(kBatchedBlocks >= 2, "a batched image has at least one full block");

// The blocks of at most kWeightGradDepth rows that `rows` rows make.
std::int64_t weight_grad_blocks(std::int64_t rows) { return (rows + kWeightGradDepth - 1) / kWeightGradDepth; }

// Every size of one convolution, checked.
struct Geometry {
  std::int64_t n, cin, h, w, cout, kh, kw, oh, ow;
  int stride, pad;
  std::int64_t k() const { return cin * kh * kw; }  // GEMM depth of the forward pass
  std::int64_t p() const { return oh * ow; }        // output pixels per image
  // A 1x1 stride-1 unpadded conv's column matrix is x itself, which the backward passes read
  // in place.
  bool needs_im2col() const { return !(kh == 1 && kw == 1 && stride == 1 && pad == 0); }
  Shape x_shape() const { return {n, cin, h, w}; }
  Shape y_shape() const { return {n, cout, oh, ow}; }
  Shape w_shape() const { return {cout, cin, kh, kw}; }
  Conv2dPlane plane() const { return {cin, h, w, pad, oh, ow}; }
  // conv2d.cl is compiled for each kernel size and stride.
  std::string options() const {
    return "-DKH=" + std::to_string(kh) + " -DKW=" + std::to_string(kw) + " -DSTRIDE=" + std::to_string(stride);
  }
};

// conv2d_bias.cl, one program for every geometry.
const std::string kBiasOptions = "-DBIAS_GRAD_LOCAL=" + std::to_string(kLocal);

Geometry geometry(const char* op, const Shape& x, const Shape& w, const Conv2dParams& p) {
  check_nchw(op, "input", x);
  check_nchw(op, "weight", w);
  if (x[1] != w[1])
    throw Error(std::string(op) + ": input " + shape_string(x) + " has " + std::to_string(x[1]) +
                " channels but weight " + shape_string(w) + " expects " + std::to_string(w[1]));
  if (p.stride < 1) throw Error(std::string(op) + ": stride must be >= 1, got " + std::to_string(p.stride));
  if (p.padding < 0) throw Error(std::string(op) + ": padding must be >= 0, got " + std::to_string(p.padding));
  Geometry g{x[0], x[1], x[2], x[3], w[0], w[2], w[3], 0, 0, p.stride, p.padding};
  g.oh = conv2d_output_size(g.h, g.kh, p.stride, p.padding);
  g.ow = conv2d_output_size(g.w, g.kw, p.stride, p.padding);
  if (g.oh < 1 || g.ow < 1)
    throw Error(std::string(op) + ": kernel " + std::to_string(g.kh) + "x" + std::to_string(g.kw) +
                " does not fit input " + std::to_string(g.h) + "x" + std::to_string(g.w) + " with padding " +
                std::to_string(p.padding));
  return g;
}

// log2 of a power of two (the kernels divide by it with shifts).
int shift_of(std::int64_t v) { return __builtin_ctzll(static_cast<unsigned long long>(v)); }

// Images per im2col chunk, within the workspace limit but at least one.
std::int64_t chunk_images(const Geometry& g, const Conv2dParams& p) {
  return std::clamp<std::int64_t>(p.max_workspace_floats / (g.k() * g.p()), 1, g.n);
}

// dy [count images from `first`, Cout, P] as one [Cout, count * P] matrix: the weight
// gradient's A when its rows are the pixels of several images. Copied into `rows` (room for
// a chunk), except that one image is read in place.
MatrixRef channel_major_dy(Context& ctx, const Geometry& g, const Tensor& dy, std::int64_t first, std::int64_t count,
                           const Tensor& rows) {
  if (count == 1) return {&dy.buffer(), first * g.cout * g.p(), g.p()};
  copy_blocks(ctx, count, g.cout, g.p(), dy, first * g.cout * g.p(), g.p(), g.cout * g.p(), rows, 0, count * g.p(),
              g.p());
  return {&rows.buffer(), 0, count * g.p()};
}

}  // namespace

std::int64_t conv2d_output_size(std::int64_t size, std::int64_t kernel, int stride, int padding) {
  if (stride < 1) throw Error("conv2d_output_size: stride must be >= 1, got " + std::to_string(stride));
  const std::int64_t span = size + 2 * padding - kernel;
  return span < 0 ? 0 : span / stride + 1;
}

Tensor conv2d_forward(Context& ctx, const Tensor& x, const Tensor& weight, const Tensor* bias,
                      const Conv2dParams& params, const Conv2dEpilogue& epilogue) {
  Tensor y = Tensor::empty(ctx, geometry("conv2d_forward", x.shape(), weight.shape(), params).y_shape());
  conv2d_forward(ctx, x, weight, bias, params, y, epilogue);
  return y;
}

void conv2d_forward(Context& ctx, const Tensor& x, const Tensor& weight, const Tensor* bias,
                    const Conv2dParams& params, Tensor& y, const Conv2dEpilogue& epilogue) {
  constexpr const char* op = "conv2d_forward";
  const Geometry g = geometry(op, x.shape(), weight.shape(), params);
  if (bias) check_shape(op, "bias", bias->shape(), {g.cout});
  check_shape(op, "y", y.shape(), g.y_shape());
  const Tensor* residual = epilogue.residual;
  if (residual) check_shape(op, "residual", residual->shape(), g.y_shape());
  if (const int tile = g.kh == g.kw ? winograd_tile(ctx.profile(), g.cin, g.kh, x.shape(), params,
                                                    WinogradCall::ForwardTransformedPerCall)
                                    : 0) {
    winograd_forward(ctx, x, winograd_weights(ctx, weight, false, tile), bias, params, y, epilogue);
    return;
  }
  const bool residual_is_y = residual && residual->buffer().mem() == y.buffer().mem() &&
                             residual->offset() == y.offset();

  const std::int64_t chunk = chunk_images(g, params);
  // im2col writes the columns in the GEMM's panel layout (no packing pass). A 1x1 stride-1
  // conv, whose columns are x itself, goes the same way: read in place, a wide x (conv_local,
  // 512 x 12544 per image) left the product at a third of its packed speed.
  const PanelLayout panels = gemm_panel_layout(g.k(), g.p());
  const Tensor col = Tensor::empty(ctx, {chunk, panels.floats()});
  GemmShape s;  // y_n [Cout, P] = W [Cout, K] x col_n [K, P] (+ y_n, which holds the bias)
  s.m = g.cout;
  s.n = g.p();
  s.k = g.k();
  // Without a residual the bias is the product's per-row (per-channel) epilogue. With one, y
  // starts as bias + residual and the product accumulates onto it (nothing to fill when y is
  // the residual and there is no bias).
  GemmEpilogue gemm_epilogue;
  gemm_epilogue.relu = epilogue.relu;
  if (!residual) {
    gemm_epilogue.row_bias = bias;
  } else {
    if (bias || !residual_is_y) {
      Conv2dBiasFillArgs fill;
      fill.channels = g.cout;
      fill.pixels = g.p();
      fill.bias = operand(bias);
      fill.residual = operand(residual);
      fill.y = operand(y);
      launch(ctx, ctx.kernel("conv2d_bias.cl", "conv2d_bias_fill", kBiasOptions),
             {to_size(vector_items(g.p())), to_size(g.cout), to_size(g.n)}, {8, 8, 1}, fill.list());
    }
    s.beta = 1.0f;
  }
  const MatrixRef w_ref{&weight.buffer(), 0, g.k()};
  const std::int64_t y_stride = g.cout * g.p();
  Im2colPanelsArgs args;
  args.plane = g.plane();
  args.panel_width = panels.width;
  args.image_stride = panels.floats();
  args.col = operand(col);
  for (std::int64_t first = 0; first < g.n; first += chunk) {
    const std::int64_t count = std::min(chunk, g.n - first);
    args.x = operand(x, first * g.cin * g.h * g.w);
    launch(ctx, ctx.kernel("conv2d.cl", "im2col_panels", g.options()),
           {to_size(panels.panels), to_size(g.cin), to_size(count)}, {kLocalX, kLocalY, 1}, args.list());
    gemm_strided_batched_panels(ctx, s, w_ref, 0, col.buffer(), 0, panels.floats(),
                                {&y.buffer(), first * y_stride, g.p()}, y_stride, count, gemm_epilogue);
  }
}

Tensor conv2d_backward_data(Context& ctx, const Tensor& dy, const Tensor& weight, const Shape& x_shape,
                            const Conv2dParams& params) {
  constexpr const char* op = "conv2d_backward_data";
  const Geometry g = geometry(op, x_shape, weight.shape(), params);
  check_shape(op, "dy", dy.shape(), g.y_shape());

  Tensor dx = Tensor::empty(ctx, g.x_shape());
  if (g.stride == 1 && g.kh == g.kw && g.kh > 1 && g.pad <= g.kh - 1) {
    // dx = conv(dy, W') with each kernel turned by 180 degrees and Cin, Cout swapped, at padding
    // KH - 1 - pad: the forward's im2col and a product of depth Cout * KH * KW that writes
    // Cin planes, where the GEMM below writes KH * KW times as many for col2im to gather.
    // Alternated with the column path in one process at the ResNet-18 stride-1 3x3 shapes,
    // batch 8, it took 0.69-0.87x the time, the flip included (docs/BENCHMARKS.md). Where the
    // forward would run by Winograd, the flip is part of the kernels' transform.
    Conv2dParams as_forward = params;
    as_forward.padding = static_cast<int>(g.kh - 1 - g.pad);
    if (const int tile =
            winograd_tile(ctx.profile(), g.cout, g.kh, dy.shape(), as_forward, WinogradCall::ForwardTransformedPerCall)) {
      winograd_forward(ctx, dy, winograd_weights(ctx, weight, true, tile), nullptr, as_forward, dx);
      return dx;
    }
    Tensor flipped = Tensor::empty(ctx, {g.cin, g.cout, g.kh, g.kw});
    FlipWeightsArgs flip;
    flip.cout = g.cout;
    flip.cin = g.cin;
    flip.run = kFlipRun;
    flip.weight = operand(weight);
    flip.flipped = operand(flipped);
    launch(ctx, ctx.kernel("conv2d.cl", "flip_weights", g.options()),
           {to_size((g.cout + kFlipRun - 1) / kFlipRun), to_size(g.cin)}, {1, kLocal}, flip.list());
    conv2d_forward(ctx, dy, flipped, nullptr, as_forward, dx);
    return dx;
  }
  GemmShape s;  // dcol_n [K, P] = W^T [K, Cout] x dy_n [Cout, P]
  s.m = g.k();
  s.n = g.p();
  s.k = g.cout;
  s.trans_a = Transpose::Yes;
  const MatrixRef w_ref{&weight.buffer(), 0, g.k()};
  const std::int64_t dy_stride = g.cout * g.p();
  if (!g.needs_im2col()) {
    gemm_strided_batched(ctx, s, w_ref, 0, {&dy.buffer(), 0, g.p()}, dy_stride,
                         {&dx.buffer(), 0, g.p()}, g.cin * g.p(), g.n);
    return dx;
  }
  const std::int64_t chunk = chunk_images(g, params);
  const Tensor col = Tensor::empty(ctx, {chunk, g.k(), g.p()});
  cl_kernel col2im = ctx.kernel("conv2d.cl", "col2im", g.options());
  Col2imArgs args;
  args.plane = g.plane();
  args.col = operand(col);
  for (std::int64_t first = 0; first < g.n; first += chunk) {
    const std::int64_t count = std::min(chunk, g.n - first);
    gemm_strided_batched(ctx, s, w_ref, 0, {&dy.buffer(), first * dy_stride, g.p()}, dy_stride,
                         {&col.buffer(), 0, g.p()}, g.k() * g.p(), count);
    args.dx = operand(dx, first * g.cin * g.h * g.w);
    launch(ctx, col2im, {to_size(g.h), to_size(count * g.cin)}, {kLocalX, 1}, args.list());
  }
  return dx;
}

Conv2dWeightGrads conv2d_backward_weights(Context& ctx, const Tensor& x, const Tensor& dy, const Shape& weight_shape,
                                          bool with_bias, const Conv2dParams& params) {
  const Geometry g = geometry("conv2d_backward_weights", x.shape(), weight_shape, params);
  Conv2dWeightGrads grads;
  grads.weight = Tensor::empty(ctx, g.w_shape());
  if (with_bias) grads.bias = Tensor::empty(ctx, {g.cout});
  conv2d_backward_weights(ctx, x, dy, params, grads.weight, with_bias ? &grads.bias : nullptr);
  return grads;
}

void conv2d_backward_weights(Context& ctx, const Tensor& x, const Tensor& dy, const Conv2dParams& params,
                             Tensor& dweight, Tensor* dbias) {
  constexpr const char* op = "conv2d_backward_weights";
  const Geometry g = geometry(op, x.shape(), dweight.shape(), params);
  check_shape(op, "dy", dy.shape(), g.y_shape());
  if (dbias) check_shape(op, "bias gradient", dbias->shape(), {g.cout});

  GemmShape s;
  s.m = g.cout;
  s.n = g.k();
  const MatrixRef dw_ref{&dweight.buffer(), 0, g.k()};
  if (!g.needs_im2col()) {
    // dW (+)= dy_n [Cout, P] x x_n^T [P, Cin], one image at a time: the GEMM packs x_n and
    // splits the long P over the cores (conv_local: 5-15% faster than the blocks below).
    s.k = g.p();
    s.trans_b = Transpose::Yes;
    for (std::int64_t image = 0; image < g.n; ++image) {
      s.beta = image == 0 ? 0.0f : 1.0f;
      gemm(ctx, s, {&dy.buffer(), image * g.cout * g.p(), g.p()}, {&x.buffer(), image * g.cin * g.p(), g.p()}, dw_ref);
    }
  } else if (g.kh == 1 && g.kw == 1) {
    // A strided 1x1 conv: dW (+)= dy [Cout, rows] x colT [rows, Cin], one product over the
    // pixels of a chunk of images (the rows, image after image): the columns gathered
    // transposed and dy laid out channel-major to match. At the downsamples, batch 8, it took
    // 0.63-0.78x the time of a product per image (alternated in one process). The blocks below,
    // whose column kernel does more per entry than this one copy, were 10-40% slower there (CPU
    // time per call).
    const std::int64_t chunk = chunk_images(g, params);
    const Tensor col = Tensor::empty(ctx, {chunk, g.p(), g.k()});
    const Tensor dy_rows = chunk > 1 ? Tensor::empty(ctx, {g.cout, chunk * g.p()}) : Tensor();
    Im2colRowsArgs args;
    args.plane = g.plane();
    args.col = operand(col);
    for (std::int64_t first = 0; first < g.n; first += chunk) {
      const std::int64_t count = std::min(chunk, g.n - first);
      args.x = operand(x, first * g.cin * g.h * g.w);
      launch(ctx, ctx.kernel("conv2d.cl", "im2col_rows", g.options()),
             {to_size(g.ow), to_size(g.oh), to_size(count * g.cin)}, {kLocalX, kLocalY, 1}, args.list());
      s.k = count * g.p();
      s.beta = first == 0 ? 0.0f : 1.0f;
      gemm(ctx, s, channel_major_dy(ctx, g, dy, first, count, dy_rows), {&col.buffer(), 0, g.k()}, dw_ref);
    }
  } else if (const int tile = g.kh == g.kw ? winograd_tile(ctx.profile(), g.cin, g.kh, x.shape(), params,
                                                           WinogradCall::WeightGradient)
                                           : 0) {
    winograd_backward_weights(ctx, x, dy, params, dweight, tile);
  } else {
    // dW [Cout, K] = the sum of dy [Cout, rows] x colT [rows, K] over blocks of at most
    // kWeightGradDepth rows, in order. The columns are written transposed, straight into the
    // blocks' GEMM panels. The rows are one image's pixels, dy read in place, except where an
    // image has fewer than kBatchedBlocks blocks and its last one is under half full: there
    // the rows are the pixels of the whole chunk, dy laid out channel-major to match, so that
    // no image pays a short product (and a read and write of dW) for its last pixels. At
    // batch 8, alternated in one process: layer4.0 (49 pixels; 2 products of depth 256 and 136
    // against 8 of 49) 0.75-0.77x the time, layer2.0 (784; 25 products against 32) 0.90-0.91x;
    // layer3.0's 196 pixels, most of a block, gave 1.02-1.10x and stay per image.
    // A row range of at least kBatchedBlocks blocks has them computed as one batch of partial
    // products (its full blocks) and one more (a partial last block), which gemm_sum_partials
    // adds up in order onto what came before: three launches, not one per block, and enough
    // tiles to share among the cores (conv1's blocks are 5 tiles wide). Fewer blocks are added
    // into dW one product at a time.
    const std::int64_t chunk = chunk_images(g, params);
    const std::int64_t image_blocks = weight_grad_blocks(g.p());
    const std::int64_t last_block = g.p() % kWeightGradDepth;
    const bool across_images =
        image_blocks < kBatchedBlocks && last_block > 0 && last_block < kWeightGradDepth / 2 && chunk > 1;
    const PanelLayout row_panels = gemm_panel_layout(1, g.k());
    const std::int64_t padded_k = row_panels.panels * row_panels.width;
    const Tensor col = Tensor::empty(ctx, {chunk * g.p() * padded_k});
    const Tensor dy_rows = across_images ? Tensor::empty(ctx, {g.cout, chunk * g.p()}) : Tensor();
    const std::int64_t most_blocks = weight_grad_blocks(across_images ? chunk * g.p() : g.p());
    const std::int64_t block_floats = g.cout * g.k();
    const Tensor partial = most_blocks >= kBatchedBlocks ? Tensor::empty(ctx, {most_blocks * block_floats}) : Tensor();
    // dW (+)= the products over `rows` rows of a (dy, [Cout, rows]) and of the columns from
    // col_offset on; beta 0 starts dW.
    const auto add_products = [&](const MatrixRef& a, std::int64_t rows, std::int64_t col_offset, float beta) {
      const std::int64_t blocks = weight_grad_blocks(rows);
      const std::int64_t full_blocks = rows / kWeightGradDepth;
      if (blocks < kBatchedBlocks) {
        for (std::int64_t p0 = 0; p0 < rows; p0 += kWeightGradDepth) {
          s.k = std::min(kWeightGradDepth, rows - p0);
          s.beta = p0 == 0 ? beta : 1.0f;
          gemm_strided_batched_panels(ctx, s, {a.buffer, a.offset + p0, a.ld}, 0, col.buffer(),
                                      col_offset + p0 * padded_k, 0, dw_ref, 0, 1);
        }
        return;
      }
      s.beta = 0.0f;
      s.k = kWeightGradDepth;
      gemm_strided_batched_panels(ctx, s, a, kWeightGradDepth, col.buffer(), col_offset, kWeightGradDepth * padded_k,
                                  {&partial.buffer(), 0, g.k()}, block_floats, full_blocks);
      if (full_blocks < blocks) {
        const std::int64_t p0 = full_blocks * kWeightGradDepth;
        s.k = rows - p0;
        gemm_strided_batched_panels(ctx, s, {a.buffer, a.offset + p0, a.ld}, 0, col.buffer(),
                                    col_offset + p0 * padded_k, 0, {&partial.buffer(), full_blocks * block_floats, g.k()},
                                    0, 1);
      }
      gemm_sum_partials(ctx, partial.buffer(), blocks, g.cout, g.k(), beta, dw_ref);
    };
    cl_kernel im2col = ctx.kernel("conv2d.cl", "im2col_rows_panels", g.options());
    Im2colRowsPanelsArgs args;
    args.plane = g.plane();
    args.width_shift = shift_of(row_panels.width);
    args.depth_shift = shift_of(kWeightGradDepth);
    args.padded_k = padded_k;
    args.col = operand(col);
    for (std::int64_t first = 0; first < g.n; first += chunk) {
      const std::int64_t count = std::min(chunk, g.n - first);
      args.x = operand(x, first * g.cin * g.h * g.w);
      args.span = across_images ? count * g.p() : g.p();
      launch(ctx, im2col, {to_size(g.oh), to_size(row_panels.panels), to_size(count)}, {kLocalX, kLocalY, 1},
             args.list());
      if (across_images) {
        add_products(channel_major_dy(ctx, g, dy, first, count, dy_rows), count * g.p(), 0, first == 0 ? 0.0f : 1.0f);
        continue;
      }
      for (std::int64_t i = 0; i < count; ++i)
        add_products({&dy.buffer(), (first + i) * g.cout * g.p(), g.p()}, g.p(), i * g.p() * padded_k,
                     first + i == 0 ? 0.0f : 1.0f);
    }
  }
  if (dbias) {
    Conv2dBiasGradArgs args;
    args.images = g.n;
    args.channels = g.cout;
    args.pixels = g.p();
    args.dy = operand(dy);
    args.db = operand(*dbias);
    launch(ctx, ctx.kernel("conv2d_bias.cl", "conv2d_bias_grad", kBiasOptions), {kLocal, to_size(g.cout)}, {kLocal, 1},
           args.list());
  }
}

}  // namespace rayonet

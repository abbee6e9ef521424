#include "core/ops/conv2d_winograd.hpp"

#include <algorithm>
#include <string>

#include "core/ops/conv2d_args.hpp"
#include "core/ops/gemm.hpp"
#include "core/ops/int_cast.hpp"
#include "core/ops/kernel_args.hpp"
#include "core/ops/nchw_checks.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

using detail::check_nchw;
using detail::check_shape;

constexpr std::int64_t kLanes = 16;     // tiles (or input channels) per work-item: float16

// The kernels of F(tile x tile, 3x3) and its (tile + 2)^2 elements per transformed tile.
struct TileKernels {
  std::int64_t elements;
  const char *source, *weights, *input, *output, *input_by_channel, *dy, *weights_grad;
};

TileKernels tile_kernels(int tile) {
  if (tile == 4)
    return {36, "conv2d_winograd4.cl", "winograd4_weights", "winograd4_input", "winograd4_output",
            "winograd4_input_by_channel", "winograd4_dy", "winograd4_weights_grad"};
  if (tile == 2)
    return {16, "conv2d_winograd.cl", "winograd_weights", "winograd_input", "winograd_output",
            "winograd_input_by_channel", "winograd_dy", "winograd_weights_grad"};
  throw Error("winograd: the tile must be 2 or 4 output pixels wide, got " + std::to_string(tile));
}

// The distance between two elements' planes: at least `floats`, an odd number of 64-byte lines.
// A work-item reads or writes all 16 (or 36) planes; a distance that is a multiple of 4 KiB put 16
// streams in one cache set (layer1's input transform at batch 8 took 2.4x the time).
std::int64_t element_stride(std::int64_t floats) {
  std::int64_t lines = (floats + 15) / 16;
  if (lines % 2 == 0) ++lines;
  return lines * 16;
}

// 1 where a transform's output of `floats` floats is to be stored past the caches: from the
// profile's streaming_store_min_kib on, it would not stay there until the product reads it.
std::int64_t streaming(const DeviceProfile& profile, std::int64_t floats) {
  const std::int64_t min_kib = profile.streaming_store_min_kib;
  return min_kib > 0 && floats * static_cast<std::int64_t>(sizeof(float)) >= min_kib * 1024 ? 1 : 0;
}

std::int64_t round_up(std::int64_t v, std::int64_t to) { return (v + to - 1) / to * to; }

// Tiles of `tile` pixels along an output dimension of `size` pixels (the last one partly outside).
std::int64_t tiles_along(std::int64_t size, int tile) { return (size + tile - 1) / tile; }

// The sizes of a 3x3 stride-1 convolution of x at `params` and its tiles per image.
struct TileGrid {
  std::int64_t n, cin, h, w, oh, ow;
  WinogradTiles tiles;  // tile_rows and tile_cols; tiles is set per chunk
  std::int64_t per_image;
};

// Throws Error (naming `op`) for an x that is not NCHW, a stride other than 1, a negative
// padding or an input the kernel does not fit.
TileGrid tile_grid(const char* op, const Shape& x, const Conv2dParams& params, int tile) {
  check_nchw(op, "input", x);
  if (params.stride != 1) throw Error(std::string(op) + ": stride must be 1, got " + std::to_string(params.stride));
  if (params.padding < 0) throw Error(std::string(op) + ": padding must be >= 0, got " + std::to_string(params.padding));
  TileGrid g;
  g.n = x[0];
  g.cin = x[1];
  g.h = x[2];
  g.w = x[3];
  g.oh = conv2d_output_size(g.h, 3, 1, params.padding);
  g.ow = conv2d_output_size(g.w, 3, 1, params.padding);
  if (g.oh < 1 || g.ow < 1)
    throw Error(std::string(op) + ": a 3x3 kernel does not fit input " + std::to_string(g.h) + "x" +
                std::to_string(g.w) + " with padding " + std::to_string(params.padding));
  g.tiles.tile_rows = tiles_along(g.oh, tile);
  g.tiles.tile_cols = tiles_along(g.ow, tile);
  g.per_image = g.tiles.tile_rows * g.tiles.tile_cols;
  return g;
}

}  // namespace

bool winograd_applies(const DeviceProfile& profile, WinogradPass pass, std::int64_t cin, std::int64_t kernel_size,
                      const Conv2dParams& params) {
  const int min_channels = pass == WinogradPass::Forward ? profile.conv_winograd_min_channels
                                                         : profile.conv_winograd_weight_grad_min_channels;
  return kernel_size == 3 && params.stride == 1 && min_channels > 0 && cin >= min_channels;
}

int winograd_tile(const DeviceProfile& profile, std::int64_t cin, std::int64_t kernel_size, const Shape& x_shape,
                  const Conv2dParams& params, WinogradCall call) {
  if (kernel_size != 3 || params.stride != 1 || x_shape.size() != 4) return 0;
  const std::int64_t oh = conv2d_output_size(x_shape[2], 3, 1, params.padding),
                     ow = conv2d_output_size(x_shape[3], 3, 1, params.padding);
  const auto tiles = [&](int tile) { return x_shape[0] * tiles_along(oh, tile) * tiles_along(ow, tile); };
  const int min_tiles4 = call == WinogradCall::ForwardTransformedOnce ? profile.conv_winograd4_min_tiles
                                                                      : profile.conv_winograd4_min_tiles_per_call;
  if (profile.conv_winograd4_min_channels > 0 && cin >= profile.conv_winograd4_min_channels &&
      tiles(4) >= min_tiles4)
    return 4;
  const WinogradPass pass = call == WinogradCall::WeightGradient ? WinogradPass::WeightGradient : WinogradPass::Forward;
  if (winograd_applies(profile, pass, cin, kernel_size, params) &&
      (call != WinogradCall::ForwardTransformedPerCall || tiles(2) >= profile.conv_winograd_min_tiles))
    return 2;
  return 0;
}

WinogradWeights winograd_weights(Context& ctx, const Tensor& weight, bool flip, int tile) {
  const TileKernels kernels = tile_kernels(tile);
  check_nchw("winograd_weights", "weight", weight.shape());
  const Shape& w = weight.shape();
  if (w[2] != 3 || w[3] != 3)
    throw Error("winograd_weights: the weight must hold 3x3 kernels, got " + shape_string(w));
  WinogradWeights out;
  out.cout = flip ? w[1] : w[0];
  out.cin = flip ? w[0] : w[1];
  out.tile = tile;
  out.u = Tensor::empty(ctx, {out.cout, kernels.elements, element_stride(out.cin)});
  WinogradWeightsArgs args;
  args.cout = out.cout;
  args.cin = out.cin;
  args.flip = flip ? 1 : 0;
  args.weight = operand(weight);
  args.u = operand(out.u);
  args.u_row = out.u.shape()[2];
  args.streaming = streaming(ctx.profile(), out.u.numel());
  launch(ctx, ctx.kernel(kernels.source, kernels.weights),
         {to_size((out.cin + kLanes - 1) / kLanes), to_size(out.cout)}, {1, 8}, args.list());
  return out;
}

void winograd_forward(Context& ctx, const Tensor& x, const WinogradWeights& u, const Tensor* bias,
                      const Conv2dParams& params, Tensor& y, const Conv2dEpilogue& epilogue) {
  constexpr const char* op = "winograd_forward";
  const TileKernels kernels = tile_kernels(u.tile);
  const std::int64_t elements = kernels.elements;
  check_shape(op, "transformed weight", u.u.shape(), {u.cout, elements, element_stride(u.cin)});
  const TileGrid g = tile_grid(op, x.shape(), params, u.tile);
  if (g.cin != u.cin)
    throw Error(std::string(op) + ": input " + shape_string(x.shape()) + " has " + std::to_string(g.cin) +
                " channels but the weight expects " + std::to_string(u.cin));
  const std::int64_t n = g.n, h = g.h, w = g.w, oh = g.oh, ow = g.ow, per_image = g.per_image;
  const Shape y_shape{n, u.cout, oh, ow};
  if (bias) check_shape(op, "bias", bias->shape(), {u.cout});
  check_shape(op, "y", y.shape(), y_shape);
  if (epilogue.residual) check_shape(op, "residual", epilogue.residual->shape(), y_shape);

  WinogradTiles tiles = g.tiles;
  // Images per chunk: V within the workspace limit, at least one image.
  const std::int64_t chunk = std::clamp<std::int64_t>(params.max_workspace_floats / (elements * u.cin * per_image), 1, n);
  const auto v_stride_for = [&](std::int64_t count) {
    return element_stride(gemm_panel_layout(u.cin, count * per_image).floats());
  };
  const auto ldm_for = [&](std::int64_t count) { return round_up(count * per_image, kLanes); };
  const Tensor v = Tensor::empty(ctx, {elements * v_stride_for(chunk)});
  const Tensor m = Tensor::empty(ctx, {elements * element_stride(u.cout * ldm_for(chunk))});

  cl_kernel input = ctx.kernel(kernels.source, kernels.input), output = ctx.kernel(kernels.source, kernels.output);
  WinogradInputArgs in;
  in.channels = u.cin;
  in.height = h;
  in.width = w;
  in.pad = params.padding;
  in.v = operand(v);
  WinogradOutputArgs out;
  out.cout = u.cout;
  out.out_height = oh;
  out.out_width = ow;
  out.m = operand(m);
  out.bias = operand(bias);
  out.relu = epilogue.relu ? 1 : 0;
  GemmShape s;  // M_e [Cout, T] = U_e [Cout, Cin] x V_e [Cin, T], e = 0 .. elements - 1
  s.m = u.cout;
  s.k = u.cin;
  for (std::int64_t first = 0; first < n; first += chunk) {
    const std::int64_t count = std::min(chunk, n - first);
    tiles.tiles = count * per_image;
    const PanelLayout panels = gemm_panel_layout(u.cin, tiles.tiles);
    in.tiles = out.tiles = tiles;
    in.panel_width = panels.width;
    in.e_stride = v_stride_for(count);
    in.streaming = streaming(ctx.profile(), elements * in.e_stride);
    in.x = operand(x, first * u.cin * h * w);
    launch(ctx, input, {to_size(panels.panels * panels.width / kLanes), to_size(u.cin)}, {1, kLanes}, in.list());
    out.ldm = ldm_for(count);
    out.e_stride = element_stride(u.cout * out.ldm);
    s.n = tiles.tiles;
    const std::int64_t u_row = u.u.shape()[2];
    gemm_strided_batched_panels(ctx, s, {&u.u.buffer(), 0, elements * u_row}, u_row, v.buffer(), 0, in.e_stride,
                                {&m.buffer(), 0, out.ldm}, out.e_stride, elements);
    const std::int64_t y_offset = first * u.cout * oh * ow;
    out.residual = epilogue.residual ? operand(*epilogue.residual, y_offset) : Operand<float>{};
    out.y = operand(y, y_offset);
    launch(ctx, output, {to_size((tiles.tiles + kLanes - 1) / kLanes), to_size(u.cout)}, {kLanes, 1}, out.list());
  }
}

void winograd_backward_weights(Context& ctx, const Tensor& x, const Tensor& dy, const Conv2dParams& params,
                               Tensor& dweight, int tile) {
  constexpr const char* op = "winograd_backward_weights";
  const TileKernels kernels = tile_kernels(tile);
  const std::int64_t elements = kernels.elements;
  check_nchw(op, "weight gradient", dweight.shape());
  const TileGrid g = tile_grid(op, x.shape(), params, tile);
  const std::int64_t n = g.n, cin = g.cin, h = g.h, w = g.w, oh = g.oh, ow = g.ow, per_image = g.per_image;
  const std::int64_t cout = dweight.shape()[0];
  check_shape(op, "weight gradient", dweight.shape(), {cout, cin, 3, 3});
  check_shape(op, "dy", dy.shape(), {n, cout, oh, ow});

  WinogradTiles tiles = g.tiles;
  const auto v_stride_for = [&](std::int64_t count) {
    return element_stride(gemm_panel_layout(count * per_image, cin).floats());
  };
  const auto ldm_for = [&](std::int64_t count) { return round_up(count * per_image, kLanes); };
  const std::int64_t per_image_floats = v_stride_for(1);
  const std::int64_t chunk = std::clamp<std::int64_t>(params.max_workspace_floats / (elements * per_image_floats), 1, n);
  const Tensor v = Tensor::empty(ctx, {elements * v_stride_for(chunk)});
  const Tensor m = Tensor::empty(ctx, {elements * element_stride(cout * ldm_for(chunk))});
  const std::int64_t du_stride = element_stride(cout * cin);
  const Tensor du = Tensor::empty(ctx, {elements * du_stride});

  cl_kernel input = ctx.kernel(kernels.source, kernels.input_by_channel),
            transform_dy = ctx.kernel(kernels.source, kernels.dy);
  WinogradInputArgs in;
  in.channels = cin;
  in.height = h;
  in.width = w;
  in.pad = params.padding;
  in.v = operand(v);
  WinogradDyArgs grad;
  grad.cout = cout;
  grad.out_height = oh;
  grad.out_width = ow;
  grad.m = operand(m);
  GemmShape s;  // dU_e [Cout, Cin] (+)= dM_e [Cout, T] x V_e^T [T, Cin], e = 0 .. elements - 1, chunk after chunk
  s.m = cout;
  s.n = cin;
  for (std::int64_t first = 0; first < n; first += chunk) {
    const std::int64_t count = std::min(chunk, n - first);
    tiles.tiles = count * per_image;
    const PanelLayout panels = gemm_panel_layout(tiles.tiles, cin);
    in.tiles = grad.tiles = tiles;
    in.panel_width = panels.width;
    in.e_stride = v_stride_for(count);
    in.streaming = streaming(ctx.profile(), elements * in.e_stride);
    in.x = operand(x, first * cin * h * w);
    launch(ctx, input, {to_size(tiles.tiles), to_size(panels.panels * panels.width / kLanes)}, {kLanes, 1},
           in.list());
    grad.ldm = ldm_for(count);
    grad.e_stride = element_stride(cout * grad.ldm);
    grad.streaming = streaming(ctx.profile(), elements * grad.e_stride);
    grad.dy = operand(dy, first * cout * oh * ow);
    launch(ctx, transform_dy, {to_size((tiles.tiles + kLanes - 1) / kLanes), to_size(cout)}, {kLanes, 1},
           grad.list());
    s.k = tiles.tiles;
    s.beta = first == 0 ? 0.0f : 1.0f;
    gemm_strided_batched_panels(ctx, s, {&m.buffer(), 0, grad.ldm}, grad.e_stride, v.buffer(), 0, in.e_stride,
                                {&du.buffer(), 0, cin}, du_stride, elements);
  }
  WinogradWeightsGradArgs out;
  out.cout = cout;
  out.cin = cin;
  out.e_stride = du_stride;
  out.du = operand(du);
  out.dw = operand(dweight);
  launch(ctx, ctx.kernel(kernels.source, kernels.weights_grad), {to_size((cin + kLanes - 1) / kLanes), to_size(cout)},
         {1, 8}, out.list());
}

}  // namespace rayonet

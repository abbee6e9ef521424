// The arguments of the kernels of kernels/conv2d.cl, conv2d_bias.cl and conv2d_winograd.cl, by name. Each
// list() writes them in the order the kernel declares them, the one place that order is
// written on the host (as core/ops/gemm_args.hpp does for the GEMM); operands' offsets are in
// elements of their buffers' blocks.
#pragma once

#include <cstdint>
#include <vector>

#include "runtime/kernel_arg.hpp"

namespace rayonet {

// The sizes every column kernel reads: an input plane of channels x height x width, zero-padded
// by pad, and its output plane of out_height x out_width pixels.
struct Conv2dPlane {
  std::int64_t channels = 0, height = 0, width = 0, pad = 0, out_height = 0, out_width = 0;
};

// im2col_panels: x -> col in the forward GEMM's panels, `panel_width` lanes each, one image
// every image_stride floats.
struct Im2colPanelsArgs {
  Conv2dPlane plane;
  std::int64_t panel_width = 0, image_stride = 0;
  Operand<float> x;
  Operand<float> col;

  std::vector<KernelArg> list() const;
};

// im2col_rows: x -> col^T, rows = output pixels.
struct Im2colRowsArgs {
  Conv2dPlane plane;
  Operand<float> x;
  Operand<float> col;

  std::vector<KernelArg> list() const;
};

// im2col_rows_panels: x -> col^T in the panels of the weight gradient's products, blocks of
// 2^depth_shift pixels, panels 2^width_shift lanes wide, rows padded_k floats apart.
struct Im2colRowsPanelsArgs {
  Conv2dPlane plane;
  int width_shift = 0, depth_shift = 0;
  std::int64_t padded_k = 0;
  std::int64_t span = 0;  // rows per range: P, or the pixels of several images
  Operand<float> x;
  Operand<float> col;

  std::vector<KernelArg> list() const;
};

// col2im: col -> dx, each input pixel gathering its taps (plane.channels is not read).
struct Col2imArgs {
  Conv2dPlane plane;
  Operand<float> col;
  Operand<float> dx;

  std::vector<KernelArg> list() const;
};

// flip_weights: W [cout, cin, KH, KW] -> W' [cin, cout, KH, KW], each kernel turned by 180
// degrees, `run` kernels per work-item.
struct FlipWeightsArgs {
  std::int64_t cout = 0, cin = 0, run = 0;
  Operand<float> weight;
  Operand<float> flipped;

  std::vector<KernelArg> list() const;
};

// conv2d_bias_fill: y[n][c][p] = bias[c] + residual[n][c][p] (each optional) over `channels`
// planes of `pixels`.
struct Conv2dBiasFillArgs {
  std::int64_t channels = 0, pixels = 0;
  Operand<float> bias;      // empty: none
  Operand<float> residual;  // empty: none
  Operand<float> y;

  std::vector<KernelArg> list() const;
};

// conv2d_bias_grad: db[c] = the sum of dy[n][c][p] over `images` and `pixels`.
struct Conv2dBiasGradArgs {
  std::int64_t images = 0, channels = 0, pixels = 0;
  Operand<float> dy;
  Operand<float> db;

  std::vector<KernelArg> list() const;
};

// winograd_weights: W -> U [cout][16][cin], each kernel turned by 180 degrees (and W read as
// [cin, cout, 3, 3]) when `flip` is 1.
struct WinogradWeightsArgs {
  std::int64_t cout = 0, cin = 0, flip = 0;
  Operand<float> weight;
  Operand<float> u;
  std::int64_t u_row = 0;  // floats from one element's row of U to the next's (>= cin)
  std::int64_t streaming = 0;  // 1: U stored past the caches (streaming_stores in the profile)

  std::vector<KernelArg> list() const;
};

// The tiles of a chunk of images: tile_rows x tile_cols per image, `tiles` in all.
struct WinogradTiles {
  std::int64_t tile_rows = 0, tile_cols = 0, tiles = 0;
};

// winograd_input and winograd_input_by_channel: x [images, channels, height, width] -> V_e
// (or V_e^T), panels `panel_width` lanes wide, element e at e * e_stride floats.
struct WinogradInputArgs {
  std::int64_t channels = 0, height = 0, width = 0, pad = 0;
  WinogradTiles tiles;
  std::int64_t panel_width = 0, e_stride = 0;
  Operand<float> x;
  Operand<float> v;
  std::int64_t streaming = 0;  // 1: V stored past the caches

  std::vector<KernelArg> list() const;
};

// winograd_output: M_e [cout, tiles] (rows ldm floats apart, element e at e * e_stride) -> y
// [images, cout, out_height, out_width], + bias, + residual (each optional), ReLU when relu is 1.
struct WinogradOutputArgs {
  std::int64_t cout = 0, out_height = 0, out_width = 0;
  WinogradTiles tiles;
  std::int64_t ldm = 0, e_stride = 0;
  Operand<float> m;
  Operand<float> bias;      // empty: none
  Operand<float> residual;  // empty: none
  std::int64_t relu = 0;
  Operand<float> y;

  std::vector<KernelArg> list() const;
};

// winograd_dy: dy [images, cout, out_height, out_width] -> dM_e [cout, tiles] (rows ldm floats
// apart, element e at e * e_stride).
struct WinogradDyArgs {
  std::int64_t cout = 0, out_height = 0, out_width = 0;
  WinogradTiles tiles;
  std::int64_t ldm = 0, e_stride = 0;
  Operand<float> dy;
  Operand<float> m;
  std::int64_t streaming = 0;  // 1: dM stored past the caches

  std::vector<KernelArg> list() const;
};

// winograd_weights_grad: dU_e [cout, cin] (element e at e * e_stride) -> dW [cout, cin, 3, 3].
struct WinogradWeightsGradArgs {
  std::int64_t cout = 0, cin = 0, e_stride = 0;
  Operand<float> du;
  Operand<float> dw;

  std::vector<KernelArg> list() const;
};

}  // namespace rayonet

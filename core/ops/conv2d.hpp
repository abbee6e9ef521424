// 2-D convolution, NCHW, fp32: y = conv(x, weight) + bias, with zero padding.
// x is [N, Cin, H, W], weight [Cout, Cin, KH, KW] (PyTorch layout), bias [Cout] (optional),
// y [N, Cout, OH, OW] with OH = (H + 2 * padding - KH) / stride + 1 (likewise OW).
// Implemented as im2col + GEMM over chunks of images: the forward and the data gradient one
// product per image (a stride-1 data gradient is the forward on dy with the kernels turned by
// 180 degrees; any other a GEMM, then a gather col2im), a 3x3 stride-1 forward with enough
// input channels by Winograd instead (conv2d_winograd.hpp), the weight gradient of a kernel larger
// than 1x1 one per block of at most 256 pixels of one image, of a 1x1 one per image (on x
// itself at stride 1).
// Every sum runs in a fixed order, so every result is bitwise reproducible. Each function
// throws Error on invalid shapes or parameters before anything is enqueued.
#pragma once

#include <cstdint>

#include "core/tensor.hpp"

namespace rayonet {

struct Conv2dParams {
  int stride = 1;
  int padding = 0;
  // Largest im2col workspace in floats: images are processed in chunks that fit, at least one
  // image per chunk (the weight gradient's columns round K up to whole GEMM panels, so theirs
  // may exceed it by up to 31 floats per output pixel). The default, 16 MiB, is half the last-level cache of the CPU this was
  // tuned on, so the GEMM reads the columns from cache right after im2col wrote them.
  std::int64_t max_workspace_floats = std::int64_t{1} << 22;
};

// (size + 2 * padding - kernel) / stride + 1, the output size along one dimension (0 when the
// kernel does not fit); throws Error when stride < 1.
std::int64_t conv2d_output_size(std::int64_t size, std::int64_t kernel, int stride, int padding);

// What conv2d_forward adds after the convolution and the bias, in this order: a residual map
// of y's shape (y itself adds onto what y holds), then a ReLU. With eval-mode batch norms
// folded into the weight and bias, a conv + BN (+ shortcut) + ReLU is one convolution.
struct Conv2dEpilogue {
  const Tensor* residual = nullptr;
  bool relu = false;
};

// bias may be null.
Tensor conv2d_forward(Context& ctx, const Tensor& x, const Tensor& weight, const Tensor* bias,
                      const Conv2dParams& params, const Conv2dEpilogue& epilogue = {});
// The same into y [N, Cout, OH, OW], a tensor of the caller's (shape checked).
void conv2d_forward(Context& ctx, const Tensor& x, const Tensor& weight, const Tensor* bias,
                    const Conv2dParams& params, Tensor& y, const Conv2dEpilogue& epilogue = {});

// dx [N, Cin, H, W] from dy [N, Cout, OH, OW]; x_shape gives H and W, which the output size
// alone does not determine when stride > 1.
Tensor conv2d_backward_data(Context& ctx, const Tensor& dy, const Tensor& weight, const Shape& x_shape,
                            const Conv2dParams& params);

struct Conv2dWeightGrads {
  Tensor weight;  // [Cout, Cin, KH, KW], summed over the batch
  Tensor bias;    // [Cout]; empty unless requested
};

// Gradients of the weight (and of the bias when with_bias) from x and dy. Images are summed
// in order 0, 1, ..., N - 1, each in blocks of pixels in order.
Conv2dWeightGrads conv2d_backward_weights(Context& ctx, const Tensor& x, const Tensor& dy, const Shape& weight_shape,
                                          bool with_bias, const Conv2dParams& params);
// The same into the caller's dweight [Cout, Cin, KH, KW] (whose shape gives the kernel) and,
// when dbias is given, dbias [Cout]: a parameter's gradient view, written without a copy.
void conv2d_backward_weights(Context& ctx, const Tensor& x, const Tensor& dy, const Conv2dParams& params,
                             Tensor& dweight, Tensor* dbias = nullptr);

}  // namespace rayonet

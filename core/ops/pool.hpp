// Pooling, NCHW, fp32.
// MaxPool2d (ResNet's stem: 3x3, stride 2, padding 1 by default) pads with -infinity, so a
// window's maximum always comes from the input; OH = (H + 2 * padding - kernel) / stride + 1.
// Global average pooling maps [N, C, H, W] to [N, C]. Backward passes are gathers with fixed
// summation orders (bitwise reproducible). Each function throws Error on invalid shapes or
// parameters before anything is enqueued.
#pragma once

#include "core/tensor.hpp"

namespace rayonet {

struct MaxPool2dParams {
  int kernel = 3;
  int stride = 2;
  int padding = 1;  // at most kernel / 2, so every window overlaps the input
};

struct MaxPool2dResult {
  Tensor output;        // [N, C, OH, OW]
  Buffer<int> indices;  // per output element, h * W + w of its maximum within its input plane
};

MaxPool2dResult maxpool2d_forward(Context& ctx, const Tensor& x, const MaxPool2dParams& params = {});

// What maxpool2d_backward folds into its store, as ResNet's stem needs it: the gradient
// plus `add`, then zero where `relu_output` (the ReLU output the pool read) is not positive.
// Each is x_shape, or null to skip.
struct MaxPoolBackwardEpilogue {
  const Tensor* add = nullptr;
  const Tensor* relu_output = nullptr;
};

// dx [N, C, H, W] (x_shape) from dy [N, C, OH, OW] and the indices of the forward pass.
Tensor maxpool2d_backward(Context& ctx, const Tensor& dy, const Buffer<int>& indices, const Shape& x_shape,
                          const MaxPool2dParams& params = {}, const MaxPoolBackwardEpilogue& epilogue = {});

Tensor global_avgpool_forward(Context& ctx, const Tensor& x);

// dx [N, C, H, W] (x_shape) from dy [N, C]: each pixel gets dy / (H * W).
Tensor global_avgpool_backward(Context& ctx, const Tensor& dy, const Shape& x_shape);

}  // namespace rayonet

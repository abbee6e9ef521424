// Elementwise ops: ReLU forward/backward, add, accumulate (y += alpha * x), scale and fill.
// All operands of one call have the same shape; outputs may alias inputs (in-place use).
// Each throws Error on a shape mismatch or an empty tensor, before anything is enqueued.
#pragma once

#include "core/tensor.hpp"

namespace rayonet {

// y = max(x, 0)
void relu_forward(Context& ctx, const Tensor& x, Tensor& y);
// dx = dy * (saved > 0); `saved` is either the forward input or the forward output (both are
// positive at the same elements), so a layer may keep whichever it already holds.
void relu_backward(Context& ctx, const Tensor& saved, const Tensor& dy, Tensor& dx);
// dx = ((a + b) + c) * (saved > 0), c optional (null): relu_backward of the sum of the
// gradients a ReLU output collects, in one pass (the same bits as adding them first).
void relu_backward_sum(Context& ctx, const Tensor& saved, const Tensor& a, const Tensor& b, const Tensor* c,
                       Tensor& dx);

// out = a + b (residual connections). Its backward is the identity to both inputs.
void add_forward(Context& ctx, const Tensor& a, const Tensor& b, Tensor& out);
// y += alpha * x (residual gradients, gradient accumulation).
void add_inplace(Context& ctx, Tensor& y, const Tensor& x, float alpha = 1.0f);

// y = alpha * x; its backward is scale_forward of the gradient by the same alpha.
void scale_forward(Context& ctx, const Tensor& x, float alpha, Tensor& y);

// Every element of t set to value (asynchronous).
void fill(Context& ctx, Tensor& t, float value);

}  // namespace rayonet

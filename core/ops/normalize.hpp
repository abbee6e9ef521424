// Row-wise L2 normalisation of [rows, cols] matrices, as F.normalize(x, p=2, dim=1, eps):
// y = x / max(||x_row||, eps).
#pragma once

#include "core/tensor.hpp"

namespace rayonet {

// y may alias x.
void l2_normalize_forward(Context& ctx, const Tensor& x, Tensor& y, float eps = 1e-12f);
// From the saved input x and the output gradient dy; dx may alias dy.
void l2_normalize_backward(Context& ctx, const Tensor& x, const Tensor& dy, Tensor& dx, float eps = 1e-12f);

}  // namespace rayonet

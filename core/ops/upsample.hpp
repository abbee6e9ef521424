// Bilinear resize of NCHW feature maps with align_corners=True, as PyTorch's
// F.interpolate(x, size, mode='bilinear', align_corners=True) (e.g. 56x56, 28x28 or 14x14 up
// to 112x112). The output size is the shape of the output tensor.
#pragma once

#include <vector>

#include "core/tensor.hpp"

namespace rayonet {

// x [N, C, H, W] -> y [N, C, H_out, W_out].
void upsample_bilinear_forward(Context& ctx, const Tensor& x, Tensor& y);
// y += upsample(x_1) + ... for 1 to 3 maps x_i of y's batch and channels (each its own H
// and W), in one pass over y: each x_i is first resized along x only (a temporary of its H
// rows at y's width), then the y pass blends those rows and adds all three into y.
void upsample_bilinear_accumulate(Context& ctx, const std::vector<Tensor>& xs, Tensor& y);
// dy [N, C, H_out, W_out] -> dx [N, C, H, W] (overwritten). A gather: each input pixel sums
// the gradients of the outputs it feeds in a fixed order, so results are deterministic.
void upsample_bilinear_backward(Context& ctx, const Tensor& dy, Tensor& dx);

}  // namespace rayonet

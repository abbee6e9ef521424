// Bilinear resize of NCHW feature maps with align_corners=True, as PyTorch's
// F.interpolate(x, size, mode='bilinear', align_corners=True), added onto a map: the encoder's
// full local map sums its projected sources (56x56, 28x28 and 14x14) at 112x112. The output
// size is the shape of the output tensor.
#pragma once

#include <vector>

#include "core/tensor.hpp"

namespace rayonet {

// y += upsample(x_1) + ... for 1 to 3 maps x_i of y's batch and channels (each its own H
// and W), in one pass over y: each x_i is first resized along x only (a temporary of its H
// rows at y's width), then the y pass blends those rows and adds all three into y.
void upsample_bilinear_accumulate(Context& ctx, const std::vector<Tensor>& xs, Tensor& y);

}  // namespace rayonet

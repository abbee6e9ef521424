// Bilinear resize of channels-last (NHWC) feature maps with align_corners=True, as PyTorch's
// F.interpolate(x, size, mode='bilinear', align_corners=True) on the NCHW map, added onto a
// map: the encoder's full local map sums its projected sources (56x56, 28x28 and 14x14) at
// 112x112. The output size is the shape of the output tensor.
#pragma once

#include <vector>

#include "core/tensor.hpp"

namespace rayonet {

// y [N, H, W, C] += upsample(x_1) + ... for 1 to 3 maps x_i [N, H_i, W_i, C] (each its own
// H and W), in one pass over y: each output pixel's channels read the four taps of each
// source as contiguous rows.
void upsample_bilinear_accumulate(Context& ctx, const std::vector<Tensor>& xs, Tensor& y);

}  // namespace rayonet

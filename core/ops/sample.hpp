// Sampling a feature map at rays, for inference: for channels-last features [B, H, W, Ch]
// and ray coordinates coords [B, T, 2] with (u, v) in [0, 1]^2 (u along the width), each
// ray's row of out [B * T, Ch] (rays x channels, row-major) is torch's
//   grid_sample(features_nchw, 2 * coords - 1, mode='bilinear', padding_mode='border',
//               align_corners=True)
// L2-normalised. Coordinates outside [0, 1] clamp to the border. (Training samples the
// encoder's sources at the rays without the full map: core/ops/sparse_sample.)
#pragma once

#include "core/tensor.hpp"

namespace rayonet {

// The sampled rows L2-normalised in one pass (C_p for the decoder): equal to sampling then
// l2_normalize_forward up to rounding of the squared norm.
void grid_sample_normalized_forward(Context& ctx, const Tensor& features, const Tensor& coords, Tensor& out,
                                    float eps = 1e-12f);

}  // namespace rayonet

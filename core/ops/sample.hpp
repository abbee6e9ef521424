// Sampling a feature map at rays, for inference: for channels-last features [B, H, W, Ch]
// and ray coordinates coords [B, T, 2] with (u, v) in [0, 1]^2 (u along the width), each
// ray's sampled row of Ch values (rays x channels, row-major) is torch's
//   grid_sample(features_nchw, 2 * coords - 1, mode='bilinear', padding_mode='border',
//               align_corners=True)
// L2-normalised. Coordinates outside [0, 1] clamp to the border. (Training samples the
// encoder's sources at the rays without the full map: core/ops/sparse_sample.)
#pragma once

#include "core/tensor.hpp"

namespace rayonet {

// The decoder's input at the rays in one pass: x0 [B * T, 2 + Ch] holds each ray's (u, v) and
// then its sampled row L2-normalised (C_p; equal to sampling then l2_normalize_forward up to
// rounding of the squared norm), relu_x0 [B * T, 2 + Ch] the ReLU of x0: the mixer's input
// and its first layer's activation (DecoderInference).
void sample_decoder_input(Context& ctx, const Tensor& features, const Tensor& coords, Tensor& x0, Tensor& relu_x0,
                          float eps = 1e-12f);

}  // namespace rayonet

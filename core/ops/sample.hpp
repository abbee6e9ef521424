// Sampling a feature map at rays: for features [B, Ch, H, W] and ray coordinates
// coords [B, T, 2] with (u, v) in [0, 1]^2 (u along the width), out [B * T, Ch] (rays x
// channels, row-major) is torch's
//   grid_sample(features, 2 * coords - 1, mode='bilinear', padding_mode='border',
//               align_corners=True)
// for each ray. Coordinates outside [0, 1] clamp to the border.
//
// The backward scatters each ray's gradient onto its four pixels. To stay deterministic
// without float atomics it is a gather over per-pixel lists of (ray, weight) built on the host
// from the coordinates (grid_sample_index), which the caller holds anyway: it generates them.
#pragma once

#include <cstdint>
#include <vector>

#include "core/tensor.hpp"

namespace rayonet {

// Gather lists for one batch of coordinates: pixel q = (b * H + y) * W + x owns entries
// [pixel_start[q], pixel_start[q + 1]) of entry_row (the output row b * T + t) and
// entry_weight, in increasing row order. The weights are bitwise those of the forward.
struct GridSampleIndex {
  std::int64_t batch = 0, rays = 0, height = 0, width = 0;
  Buffer<int> pixel_start;  // batch * height * width + 1
  Buffer<int> entry_row;
  Buffer<float> entry_weight;
};

// coords: B * T * 2 host values laid out as [B, T, 2], the same values as the forward's
// coords tensor; all finite. Uploads the lists (blocking).
GridSampleIndex grid_sample_index(Context& ctx, const std::vector<float>& coords, std::int64_t batch, std::int64_t rays,
                                  std::int64_t height, std::int64_t width);

void grid_sample_forward(Context& ctx, const Tensor& features, const Tensor& coords, Tensor& out);

// l2_normalize_forward(grid_sample_forward(features, coords)) per ray in one pass (inference:
// C_p for the decoder), equal to the two ops up to rounding of the squared norm.
void grid_sample_normalized_forward(Context& ctx, const Tensor& features, const Tensor& coords, Tensor& out,
                                    float eps = 1e-12f);

// dout [B * T, Ch] -> dfeatures [B, Ch, H, W] (overwritten; pixels no ray reaches get 0).
// No gradient flows to the coordinates.
void grid_sample_backward(Context& ctx, const GridSampleIndex& index, const Tensor& dout, Tensor& dfeatures);

}  // namespace rayonet

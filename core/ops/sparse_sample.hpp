// Sampling an upsampled feature map at rays without building the upsampled map. For features
// [B, Ch, h, w], the op is
//   grid_sample(upsample_bilinear(features, (H, W), align_corners=True), 2 * coords - 1,
//               mode='bilinear', padding_mode='border', align_corners=True)
// (core/ops/upsample and core/ops/sample in sequence). Both steps are linear, so each ray is
// a weighted sum of at most 16 pixels of the small map; the host folds the weights
// (sparse_sample_index) and the kernels apply them, forward and transposed. Ray-ONet's local
// feature samples layer1..3 this way at 1024 rays instead of upsampling them to 112 x 112.
// With (H, W) = (h, w) it is plain grid sampling.
#pragma once

#include <vector>

#include "core/tensor.hpp"

namespace rayonet {

struct SparseSampleIndex {
  std::int64_t batch = 0, rays = 0, height = 0, width = 0;  // B, T and the small map's h, w
  Buffer<int> ray_start;      // B * T + 1: ray r owns entries [ray_start[r], ray_start[r + 1])
  Buffer<int> ray_pixel;      // y * w + x within the image
  Buffer<float> ray_weight;
  Buffer<int> pixel_start;    // B * h * w + 1: the same entries grouped by pixel, rays ascending
  Buffer<int> entry_ray;
  Buffer<float> entry_weight;
};

// coords: [B, T, 2] host values (u, v), finite. (up_h, up_w) is the size the map is upsampled
// to before sampling; (h, w) the map's own size. Weights are folded in double and rounded once.
SparseSampleIndex sparse_sample_index(Context& ctx, const std::vector<float>& coords, std::int64_t batch,
                                      std::int64_t rays, std::int64_t h, std::int64_t w, std::int64_t up_h,
                                      std::int64_t up_w);

// out: a [B * T, >= Ch] tensor; columns [col, col + Ch) of each row are written (so several
// maps can fill one row-major concatenation).
void sparse_sample_forward(Context& ctx, const SparseSampleIndex& index, const Tensor& features, Tensor& out,
                           std::int64_t col = 0);

// dfeatures [B, Ch, h, w] (overwritten) from columns [col, col + Ch) of dout [B * T, >= Ch].
void sparse_sample_backward(Context& ctx, const SparseSampleIndex& index, const Tensor& dout, Tensor& dfeatures,
                            std::int64_t col = 0);

}  // namespace rayonet

// Bilinear sampling of channels-last feature maps at ray coordinates, as torch grid_sample (of
// the NCHW map) with
// mode='bilinear', padding_mode='border', align_corners=True at grid (2u - 1, 2v - 1).
// Contraction into fma stays off, so the weights round alike on every device.
#pragma OPENCL FP_CONTRACT OFF

// Border-clamped pixel position of coordinate u in [0, 1] along an axis of `size` pixels.
inline float source_position(const float u, const int size) {
  const float g = 2.0f * u - 1.0f;
  const float x = (g + 1.0f) * 0.5f * (float)(size - 1);
  return fmin(fmax(x, 0.0f), (float)(size - 1));
}

// Bilinear sampling (taps right of / below the last pixel have weight 0, as in torch) of a
// channels-last map [B, H, W, channels], then the row-wise L2 normalisation (normalize.cl) in
// one pass, for inference: one work-item per ray reads its four taps as contiguous rows of
// channels, VEC at a time (vector_io.cl), and rescales its row while it is still in cache.
// out[ray] = s / max(||s||, eps) for the sampled s; the squares are summed lane by lane, the
// lanes then in a fixed order.
#include "vector_io.cl"

__kernel void grid_sample_rays_normalized(const int channels, const int height, const int width, const int rays,
                                          const int total_rays, const float eps, __global const float* features,
                                          const int f_off, __global const float* coords, const int c_off,
                                          __global float* out, const int o_off) {
  const int ray = get_global_id(0);
  if (ray >= total_rays) return;
  const int b = ray / rays;
  const float x = source_position(coords[c_off + 2 * ray], width);
  const float y = source_position(coords[c_off + 2 * ray + 1], height);
  const int x0 = (int)x, y0 = (int)y;
  const float wx1 = x - (float)x0, wy1 = y - (float)y0;
  const float wx0 = 1.0f - wx1, wy0 = 1.0f - wy1;
  // A missing right or lower tap has weight 0; reading the pixel itself keeps the loop uniform.
  const int dx = x0 + 1 < width ? channels : 0, dy = y0 + 1 < height ? width * channels : 0;
  const float w00 = wy0 * wx0, w01 = dx ? wy0 * wx1 : 0.0f, w10 = dy ? wy1 * wx0 : 0.0f,
              w11 = dx && dy ? wy1 * wx1 : 0.0f;
  __global const float* pixel = features + f_off + ((b * height + y0) * width + x0) * channels;
  __global float* row = out + o_off + ray * channels;
  floatV sq = (floatV)0.0f;
  for (int ch = 0; ch < channels; ch += VEC) {
    const int valid = channels - ch;
    __global const float* m = pixel + ch;
    floatV acc = w00 * load_vec(m, valid);
    acc += w01 * load_vec(m + dx, valid);
    acc += w10 * load_vec(m + dy, valid);
    acc += w11 * load_vec(m + dx + dy, valid);
    store_vec(acc, row + ch, valid);
    sq += acc * acc;
  }
  const float inv = 1.0f / fmax(sqrt(lane_sum(sq)), eps);
  for (int ch = 0; ch < channels; ch += VEC) {
    const int valid = channels - ch;
    store_vec(inv * load_vec(row + ch, valid), row + ch, valid);
  }
}

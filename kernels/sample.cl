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

// The decoder's input at rays, for inference: bilinear sampling (taps right of / below the
// last pixel have weight 0, as in torch) of a channels-last map [B, H, W, channels], the
// row-wise L2 normalisation (normalize.cl), the concatenation after the ray's coordinates and
// its ReLU, in one pass. One work-item per ray reads its four taps as contiguous rows of
// channels, VEC at a time (vector_io.cl), and rescales its row while it is still in cache:
//   x0[ray] = (u, v, s / max(||s||, eps)) for the sampled s, a0[ray] = relu(x0[ray]),
// rows of channels + 2 floats. The squares are summed lane by lane, the lanes then in a fixed
// order.
#include "vector_io.cl"

__kernel void mixer_input_rays(const int channels, const int height, const int width, const int rays,
                               const int total_rays, const float eps, __global const float* features,
                               const int f_off, __global const float* coords, const int c_off,
                               __global float* x0, const int x0_off, __global float* a0, const int a0_off) {
  const int ray = get_global_id(0);
  if (ray >= total_rays) return;
  const int b = ray / rays;
  const float u = coords[c_off + 2 * ray], v = coords[c_off + 2 * ray + 1];
  const float x = source_position(u, width), y = source_position(v, height);
  const int x0i = (int)x, y0i = (int)y;
  const float wx1 = x - (float)x0i, wy1 = y - (float)y0i;
  const float wx0 = 1.0f - wx1, wy0 = 1.0f - wy1;
  // A missing right or lower tap has weight 0; reading the pixel itself keeps the loop uniform.
  const int dx = x0i + 1 < width ? channels : 0, dy = y0i + 1 < height ? width * channels : 0;
  const float w00 = wy0 * wx0, w01 = dx ? wy0 * wx1 : 0.0f, w10 = dy ? wy1 * wx0 : 0.0f,
              w11 = dx && dy ? wy1 * wx1 : 0.0f;
  __global const float* pixel = features + f_off + ((b * height + y0i) * width + x0i) * channels;
  const int cols = channels + 2;
  __global float* row = x0 + x0_off + ray * cols;
  __global float* relu_row = a0 + a0_off + ray * cols;
  row[0] = u;
  row[1] = v;
  relu_row[0] = fmax(u, 0.0f);
  relu_row[1] = fmax(v, 0.0f);
  floatV sq = (floatV)0.0f;
  for (int ch = 0; ch < channels; ch += VEC) {
    const int valid = channels - ch;
    __global const float* m = pixel + ch;
    floatV acc = w00 * load_vec(m, valid);
    acc += w01 * load_vec(m + dx, valid);
    acc += w10 * load_vec(m + dy, valid);
    acc += w11 * load_vec(m + dx + dy, valid);
    store_vec(acc, row + 2 + ch, valid);
    sq += acc * acc;
  }
  const float inv = 1.0f / fmax(sqrt(lane_sum(sq)), eps);
  for (int ch = 0; ch < channels; ch += VEC) {
    const int valid = channels - ch;
    const floatV n = inv * load_vec(row + 2 + ch, valid);
    store_vec(n, row + 2 + ch, valid);
    store_vec(fmax(n, (floatV)0.0f), relu_row + 2 + ch, valid);
  }
}

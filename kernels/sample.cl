// Bilinear sampling of NCHW feature maps at ray coordinates, as torch grid_sample with
// mode='bilinear', padding_mode='border', align_corners=True at grid (2u - 1, 2v - 1).
// The source position and the tap weights are computed exactly as the host builds the
// backward's gather lists (core/ops/sample.cpp: ray_taps); contraction into fma is switched
// off so both sides round identically and the backward uses the forward's very weights.
#pragma OPENCL FP_CONTRACT OFF

// Border-clamped pixel position of coordinate u in [0, 1] along an axis of `size` pixels.
inline float source_position(const float u, const int size) {
  const float g = 2.0f * u - 1.0f;
  const float x = (g + 1.0f) * 0.5f * (float)(size - 1);
  return fmin(fmax(x, 0.0f), (float)(size - 1));
}

// One work-item per (channel, ray): out[ray, ch] for rays = b * T + t, written row-major
// [B * T, Ch]. The taps right of / below the last pixel (weight 0 there) are skipped, as in
// torch.
__kernel void grid_sample_rays_forward(const int channels, const int height, const int width, const int rays,
                                       const int total_rays, __global const float* features, const int f_off,
                                       __global const float* coords, const int c_off, __global float* out,
                                       const int o_off) {
  const int ch = get_global_id(0), ray = get_global_id(1);
  if (ch >= channels || ray >= total_rays) return;
  const int b = ray / rays;
  const float x = source_position(coords[c_off + 2 * ray], width);
  const float y = source_position(coords[c_off + 2 * ray + 1], height);
  const int x0 = (int)x, y0 = (int)y;  // x, y >= 0: truncation is floor
  const float wx1 = x - (float)x0, wy1 = y - (float)y0;
  const float wx0 = 1.0f - wx1, wy0 = 1.0f - wy1;
  const bool has_x1 = x0 + 1 < width, has_y1 = y0 + 1 < height;
  __global const float* map = features + f_off + (b * channels + ch) * height * width;
  float acc = wy0 * wx0 * map[y0 * width + x0];
  if (has_x1) acc += wy0 * wx1 * map[y0 * width + x0 + 1];
  if (has_y1) acc += wy1 * wx0 * map[(y0 + 1) * width + x0];
  if (has_x1 && has_y1) acc += wy1 * wx1 * map[(y0 + 1) * width + x0 + 1];
  out[o_off + ray * channels + ch] = acc;
}

// Backward to the feature map as a gather: pixel q = (b * H + y) * W + x owns the entries
// [pixel_start[q], pixel_start[q + 1]) of (output row, weight) pairs, listed by the host in
// increasing row order; each work-item (channel, pixel, image) sums them in that order.
// Every pixel is written, those that no ray reaches with 0.
__kernel void grid_sample_rays_backward(const int channels, const int pixels, __global const int* pixel_start,
                                        __global const int* entry_row, __global const float* entry_weight,
                                        __global const float* dout, const int d_off, __global float* dfeatures,
                                        const int df_off) {
  const int ch = get_global_id(0), pixel = get_global_id(1), b = get_global_id(2);
  if (ch >= channels || pixel >= pixels) return;
  const int q = b * pixels + pixel;
  float acc = 0.0f;
  for (int e = pixel_start[q]; e < pixel_start[q + 1]; ++e)
    acc += entry_weight[e] * dout[d_off + entry_row[e] * channels + ch];
  dfeatures[df_off + (b * channels + ch) * pixels + pixel] = acc;
}

// grid_sample_rays_forward then the row-wise L2 normalisation (normalize.cl) in one pass, for
// inference: one work-item per ray loops over the channels, so neighbouring work-items read
// neighbouring pixels of each channel plane, and the ray's row is rescaled while it is still
// in cache. out[ray] = s / max(||s||, eps) for the sampled s.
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
  const int dx = x0 + 1 < width ? 1 : 0, dy = y0 + 1 < height ? width : 0;
  const float w00 = wy0 * wx0, w01 = dx ? wy0 * wx1 : 0.0f, w10 = dy ? wy1 * wx0 : 0.0f,
              w11 = dx && dy ? wy1 * wx1 : 0.0f;
  const int plane = height * width;
  __global const float* map = features + f_off + b * channels * plane + y0 * width + x0;
  __global float* row = out + o_off + ray * channels;
  float sq = 0.0f;
  for (int ch = 0; ch < channels; ++ch) {
    __global const float* m = map + ch * plane;
    float acc = w00 * m[0];
    acc += w01 * m[dx];
    acc += w10 * m[dy];
    acc += w11 * m[dx + dy];
    row[ch] = acc;
    sq += acc * acc;
  }
  const float inv = 1.0f / fmax(sqrt(sq), eps);
  for (int ch = 0; ch < channels; ++ch) row[ch] *= inv;
}

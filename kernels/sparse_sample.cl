// Sampling a feature map at rays through a host-built sparse operator: each ray reads a short
// list of (pixel, weight) pairs. It is bilinear sampling of an align_corners bilinear upsample
// of the map, folded into one set of weights (core/ops/sparse_sample.hpp), so the upsampled
// map never exists. Both kernels sum in the host's list order: deterministic, no atomics.

#define VEC 16  // load_vec (vector_io.cl) on the backward's 16 channels
#include "vector_io.cl"

// One work-item per (channel, ray): out[ray * ld + col + ch] = sum over the ray's entries of
// weight * features[b, ch, pixel], b = ray / rays_per_image.
__kernel void sparse_sample_forward(const int channels, const int pixels, const int rays_per_image,
                                    const int total_rays, __global const int* ray_start,
                                    __global const int* ray_pixel, __global const float* ray_weight,
                                    __global const float* features, const int f_off, __global float* out,
                                    const int o_off, const int o_ld) {
  const int ch = get_global_id(0), ray = get_global_id(1);
  if (ch >= channels || ray >= total_rays) return;
  __global const float* map = features + f_off + ((ray / rays_per_image) * channels + ch) * pixels;
  float acc = 0.0f;
  for (int e = ray_start[ray]; e < ray_start[ray + 1]; ++e) acc += ray_weight[e] * map[ray_pixel[e]];
  out[o_off + ray * o_ld + ch] = acc;
}

// The transpose, as a gather: pixel q = b * pixels + p owns entries [pixel_start[q],
// pixel_start[q + 1]) of (ray, weight) pairs in increasing ray order, and dfeatures[b, ch, p] =
// the sum of weight * dout[ray * ld + ch] over them; every pixel is written. Work-item
// (p, v, b) sums channels [16 v, 16 v + 16) of pixel p as one vector, each entry's 16 values
// one load: a work-item per (channel, pixel) paid PoCL's per-item cost 16 times as often,
// most of the map's pixels being ones no ray reaches.
__kernel void sparse_sample_backward(const int channels, const int pixels, __global const int* pixel_start,
                                     __global const int* entry_ray, __global const float* entry_weight,
                                     __global const float* dout, const int d_off, const int d_ld,
                                     __global float* dfeatures, const int df_off) {
  const int pixel = get_global_id(0), c0 = get_global_id(1) * 16, b = get_global_id(2);
  if (pixel >= pixels || c0 >= channels) return;
  const int q = b * pixels + pixel, lanes = min(16, channels - c0);
  float16 acc = (float16)0.0f;
  for (int e = pixel_start[q]; e < pixel_start[q + 1]; ++e)
    acc += entry_weight[e] * load_vec(dout + d_off + entry_ray[e] * d_ld + c0, lanes);
  __global float* out = dfeatures + df_off + (b * channels + c0) * pixels + pixel;
  for (int l = 0; l < lanes; ++l) out[l * pixels] = ((const float*)&acc)[l];
}

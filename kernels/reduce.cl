// Deterministic per-channel reductions in two passes. A partial kernel writes one result per
// (block, channel) into [P, W] arrays (P partials for each of W channels); a merge kernel then
// combines the P partials of each channel in index order. No step depends on scheduling, so
// equal inputs give bitwise-equal outputs on every run.
//
// Two layouts:
//   rows:   a row-major [R, C] matrix reduced over its rows per column (BatchNorm1d on rays);
//           one work-item per (VEC columns, block of rows), columns in the vector lanes.
//   planes: [N, C, HW] (NCHW) reduced over N and HW per channel; one work-item per (lane,
//           channel, block of images), lane l reading the VEC values at l * VEC,
//           (l + LANES) * VEC, ... of each plane, so neighbouring work-items read neighbouring floats.
//           With GROUP_REDUCE (the gpu profile) the LANES work-items of a group combine their
//           results in __local memory with a fixed-order tree, and each group writes one partial
//           per channel, LANES times fewer for the merge (LANES must be a power of two).
#ifndef LANES
#define LANES 64  // local size along dimension 0 of the planes kernels
#endif
#ifndef GROUP_REDUCE
#define GROUP_REDUCE 0
#endif
#include "vector_io.cl"

// p[j] - shift[j] for the VEC values at p, zero for j >= valid (a row or plane that ends
// inside the vector).
floatV deviations(__global const float* p, const int valid, const floatV shift) {
  if (valid >= VEC) return vloadV(0, p) - shift;
  const floatV v = load_vec(p, valid);
  float d[VEC];
  vstoreV(v - shift, 0, d);
  for (int j = valid; j < VEC; ++j) d[j] = 0.0f;
  return vloadV(0, d);
}

// Moments partials are three [P, W] arrays at part: count, mean, M2 (sum of squared deviations).
// A block's values are summed relative to a value of the block, so the sum of squares does not
// cancel catastrophically when |mean| >> std.
void block_moments(const int count, const float shift, const float s1, const float s2, float* n, float* mean,
                   float* m2) {
  *n = (float)count;
  *mean = count > 0 ? shift + s1 / *n : 0.0f;
  *m2 = count > 0 ? fmax(s2 - s1 * (s1 / *n), 0.0f) : 0.0f;
}

void store_moments(__global float* part, const int stride, const int index, const int count, const float shift,
                   const float s1, const float s2) {
  float n, mean, m2;
  block_moments(count, shift, s1, s2, &n, &mean, &m2);
  part[index] = n;
  part[stride + index] = mean;
  part[2 * stride + index] = m2;
}

#if GROUP_REDUCE
// Chan's pairwise update of (n, m, m2) at slot i with slot j, in __local memory.
void combine_moments(__local float* n, __local float* m, __local float* m2, const int i, const int j) {
  const float nb = n[j];
  if (nb == 0.0f) return;
  const float na = n[i], total = na + nb;
  const float delta = m[j] - m[i];
  const float w = nb / total;
  m[i] = fma(delta, w, m[i]);
  m2[i] += m2[j] + delta * delta * na * w;
  n[i] = total;
}
#endif

__kernel void moments_rows_partial(const int R, const int C, const int rows_per_block, const int parts,
                                   __global const float* x, const int x_off, __global float* part,
                                   const int part_off) {
  const int c0 = get_global_id(0) * VEC;
  const int blk = get_global_id(1);
  if (c0 >= C || blk >= parts) return;
  const int valid = min(VEC, C - c0);
  const int r0 = blk * rows_per_block;
  const int r1 = min(R, r0 + rows_per_block);
  x += x_off + c0;
  const floatV shift = deviations(x + r0 * C, valid, (floatV)(0.0f));
  floatV s1 = 0.0f, s2 = 0.0f;
  for (int r = r0; r < r1; ++r) {
    const floatV d = deviations(x + r * C, valid, shift);
    s1 += d;
    s2 = fma(d, d, s2);
  }
  float sh[VEC], a[VEC], b[VEC];
  vstoreV(shift, 0, sh);
  vstoreV(s1, 0, a);
  vstoreV(s2, 0, b);
  for (int j = 0; j < valid; ++j)
    store_moments(part + part_off, parts * C, blk * C + c0 + j, r1 - r0, sh[j], a[j], b[j]);
}

__kernel void moments_planes_partial(const int N, const int C, const int HW, const int planes_per_block,
                                     const int parts, __global const float* x, const int x_off,
                                     __global float* part, const int part_off) {
  const int lane = get_local_id(0);
  const int c = get_group_id(1);
  const int blk = get_group_id(2);
  const int n0 = blk * planes_per_block;
  const int n1 = min(N, n0 + planes_per_block);
  x += x_off + c * HW;
  const float shift = x[n0 * C * HW + min(lane * VEC, HW - 1)];
  floatV s1 = 0.0f, s2 = 0.0f;
  for (int n = n0; n < n1; ++n) {
    __global const float* plane = x + n * C * HW;
    for (int k = lane * VEC; k < HW; k += LANES * VEC) {
      const floatV d = deviations(plane + k, HW - k, (floatV)(shift));
      s1 += d;
      s2 = fma(d, d, s2);
    }
  }
  int per_plane = 0;
  for (int k = lane * VEC; k < HW; k += LANES * VEC) per_plane += min(VEC, HW - k);
#if GROUP_REDUCE
  // Each lane's (count, mean, M2) into __local slots, then a tree of halving steps: slot l takes
  // slot l + step, so the order of the combines is fixed. Counts are exact in float (< 2^24).
  __local float n_l[LANES], m_l[LANES], m2_l[LANES];
  float lane_n, lane_mean, lane_m2;
  block_moments((n1 - n0) * per_plane, shift, lane_sum(s1), lane_sum(s2), &lane_n, &lane_mean, &lane_m2);
  n_l[lane] = lane_n;
  m_l[lane] = lane_mean;
  m2_l[lane] = lane_m2;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int step = LANES / 2; step > 0; step /= 2) {
    if (lane < step) combine_moments(n_l, m_l, m2_l, lane, lane + step);
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (lane == 0) {
    __global float* out = part + part_off + blk * C + c;
    out[0] = n_l[0];
    out[parts * C] = m_l[0];
    out[2 * parts * C] = m2_l[0];
  }
#else
  store_moments(part + part_off, parts * C, (blk * LANES + lane) * C + c, (n1 - n0) * per_plane, shift,
                lane_sum(s1), lane_sum(s2));
#endif
}

// Chan et al.'s pairwise update, applied to the partials of one channel in index order; counts
// are exact integers, so the result only depends on the data. Writes mean and the biased variance.
__kernel void moments_merge(const int W, const int parts, __global const float* part, const int part_off,
                            __global float* mean, const int mean_off, __global float* var, const int var_off) {
  const int c = get_global_id(0);
  if (c >= W) return;
  part += part_off + c;
  const int stride = parts * W;
  int n = 0;
  float m = 0.0f, m2 = 0.0f;
  for (int p = 0; p < parts; ++p) {
    const int nb = (int)part[p * W];
    if (nb == 0) continue;
    const float delta = part[stride + p * W] - m;
    const float w = (float)nb / (float)(n + nb);
    m = fma(delta, w, m);
    m2 += part[2 * stride + p * W] + delta * delta * (float)n * w;
    n += nb;
  }
  mean[mean_off + c] = m;
  var[var_off + c] = m2 / (float)n;
}

// Sums partials are two [P, W] arrays: sum of a, and sum of a * (b - shift[c]).
__kernel void sums_rows_partial(const int R, const int C, const int rows_per_block, const int parts,
                                __global const float* a, const int a_off, __global const float* b, const int b_off,
                                __global const float* shift, const int shift_off, __global float* part,
                                const int part_off) {
  const int c0 = get_global_id(0) * VEC;
  const int blk = get_global_id(1);
  if (c0 >= C || blk >= parts) return;
  const int valid = min(VEC, C - c0);
  const int r0 = blk * rows_per_block;
  const int r1 = min(R, r0 + rows_per_block);
  a += a_off + c0;
  b += b_off + c0;
  const floatV s = deviations(shift + shift_off + c0, valid, (floatV)(0.0f));
  floatV sa = 0.0f, sab = 0.0f;
  for (int r = r0; r < r1; ++r) {
    const floatV va = deviations(a + r * C, valid, (floatV)(0.0f));
    sa += va;
    sab = fma(va, deviations(b + r * C, valid, s), sab);
  }
  float ta[VEC], tab[VEC];
  vstoreV(sa, 0, ta);
  vstoreV(sab, 0, tab);
  for (int j = 0; j < valid; ++j) {
    part[part_off + blk * C + c0 + j] = ta[j];
    part[part_off + parts * C + blk * C + c0 + j] = tab[j];
  }
}

__kernel void sums_planes_partial(const int N, const int C, const int HW, const int planes_per_block,
                                  const int parts, __global const float* a, const int a_off,
                                  __global const float* b, const int b_off, __global const float* shift,
                                  const int shift_off, __global float* part, const int part_off) {
  const int lane = get_local_id(0);
  const int c = get_group_id(1);
  const int blk = get_group_id(2);
  const int n0 = blk * planes_per_block;
  const int n1 = min(N, n0 + planes_per_block);
  a += a_off + c * HW;
  b += b_off + c * HW;
  const floatV s = shift[shift_off + c];
  floatV sa = 0.0f, sab = 0.0f;
  for (int n = n0; n < n1; ++n) {
    const int base = n * C * HW;
    for (int k = lane * VEC; k < HW; k += LANES * VEC) {
      const floatV va = deviations(a + base + k, HW - k, (floatV)(0.0f));
      sa += va;
      sab = fma(va, deviations(b + base + k, HW - k, s), sab);
    }
  }
#if GROUP_REDUCE
  // The lanes' sums added in halving steps in __local memory (slot l += slot l + step): fixed order.
  __local float sa_l[LANES], sab_l[LANES];
  sa_l[lane] = lane_sum(sa);
  sab_l[lane] = lane_sum(sab);
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int step = LANES / 2; step > 0; step /= 2) {
    if (lane < step) {
      sa_l[lane] += sa_l[lane + step];
      sab_l[lane] += sab_l[lane + step];
    }
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (lane == 0) {
    part[part_off + blk * C + c] = sa_l[0];
    part[part_off + parts * C + blk * C + c] = sab_l[0];
  }
#else
  const int index = (blk * LANES + lane) * C + c;
  part[part_off + index] = lane_sum(sa);
  part[part_off + parts * C + index] = lane_sum(sab);
#endif
}

// Sums the partials of each of W outputs in index order, for both arrays of a sums partial.
__kernel void sums_merge(const int W, const int parts, __global const float* part, const int part_off,
                         __global float* out_a, const int a_off, __global float* out_b, const int b_off) {
  const int j = get_global_id(0);
  if (j >= W) return;
  part += part_off + j;
  const int stride = parts * W;
  float sa = 0.0f, sb = 0.0f;
  for (int p = 0; p < parts; ++p) {
    sa += part[p * W];
    sb += part[stride + p * W];
  }
  out_a[a_off + j] = sa;
  out_b[b_off + j] = sb;
}

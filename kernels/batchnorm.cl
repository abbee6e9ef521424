// Batch normalisation over a tensor seen as [outer, C, inner] (see kernels/reduce.cl): NCHW
// images, or row-major [R, C] ray batches (inner = 1). The statistics come from the
// reductions of reduce.cl; these kernels are the per-channel steps and the elementwise passes.
//
// Elementwise kernels see the data as `rows` contiguous rows of `width` floats.
// - Rows layout: a row is one ray and the lanes are channels. Work-item (i, j) takes the VEC
//   channels from i * VEC in each of rows [j * ROWS_PER_ITEM, ...).
// - Planes layout: a row is one (image, channel) plane of HW floats, all of channel row % C.
//   Work-item (i, j) takes ROWS_PER_ITEM vectors of plane j, interleaved with the other items
//   of its group (plane_column), so a group covers one contiguous run of the plane. Rows of a
//   plane apart would put every vector on its own page.
#include "vector_io.cl"
#ifndef ROWS_PER_ITEM
#define ROWS_PER_ITEM 16
#endif

// The per-channel values p[c] of the VEC lanes at (row, col).
floatV per_channel(__global const float* p, const int row, const int col, const int C, const int planes,
                   const int valid) {
  return planes ? (floatV)(p[row % C]) : load_vec(p + col, valid);
}

// Planes layout: the first column of this work-item's t-th vector.
int plane_column(const int t) {
  return ((get_group_id(0) * ROWS_PER_ITEM + t) * get_local_size(0) + get_local_id(0)) * VEC;
}

// Train mode, per channel: mean and var hold the batch statistics (var biased). Updates the
// running statistics as PyTorch does, with the unbiased variance (unbias = n / (n - 1)).
__kernel void bn_stats_train(const int C, const float momentum, const float eps, const float unbias,
                             __global const float* mean, const int mean_off, __global const float* var,
                             const int var_off, __global float* running_mean, const int rm_off,
                             __global float* running_var, const int rv_off, __global float* inv_std,
                             const int inv_off) {
  const int c = get_global_id(0);
  if (c >= C) return;
  const float m = mean[mean_off + c], v = var[var_off + c];
  running_mean[rm_off + c] = (1.0f - momentum) * running_mean[rm_off + c] + momentum * m;
  running_var[rv_off + c] = (1.0f - momentum) * running_var[rv_off + c] + momentum * (v * unbias);
  inv_std[inv_off + c] = 1.0f / sqrt(v + eps);
}

// Eval mode, per channel: normalise with the running statistics.
__kernel void bn_stats_eval(const int C, const float eps, __global const float* running_mean, const int rm_off,
                            __global const float* running_var, const int rv_off, __global float* mean,
                            const int mean_off, __global float* inv_std, const int inv_off) {
  const int c = get_global_id(0);
  if (c >= C) return;
  mean[mean_off + c] = running_mean[rm_off + c];
  inv_std[inv_off + c] = 1.0f / sqrt(running_var[rv_off + c] + eps);
}

// out = (x - mean) * inv_std, then * gamma + beta when affine, then + residual when it is not
// null, then max(., 0) when relu: a ResNet block's BN, shortcut and ReLU in one pass.
__kernel void bn_forward(const int width, const int rows, const int C, const int planes, const int affine,
                         __global const float* x, const int x_off, __global const float* mean, const int mean_off,
                         __global const float* inv_std, const int inv_off, __global const float* gamma,
                         const int gamma_off, __global const float* beta, const int beta_off,
                         __global const float* residual, const int residual_off, const int relu,
                         __global float* out, const int out_off) {
  const int row = planes ? get_global_id(1) : get_global_id(1) * ROWS_PER_ITEM;
  const int lane_col = planes ? 0 : get_global_id(0) * VEC;
  if (row >= rows || lane_col >= width) return;
  // Per-channel values of the lanes: one channel per work-item in the planes layout.
  const int valid_lanes = min(VEC, width - lane_col);
  const floatV m = per_channel(mean + mean_off, row, lane_col, C, planes, valid_lanes);
  const floatV s = per_channel(inv_std + inv_off, row, lane_col, C, planes, valid_lanes);
  const floatV g = affine ? per_channel(gamma + gamma_off, row, lane_col, C, planes, valid_lanes) : (floatV)1.0f;
  const floatV b = affine ? per_channel(beta + beta_off, row, lane_col, C, planes, valid_lanes) : (floatV)0.0f;
  for (int t = 0; t < ROWS_PER_ITEM; ++t) {
    const int r = planes ? row : row + t, col = planes ? plane_column(t) : lane_col;
    if (r >= rows || col >= width) break;
    const int i = r * width + col, valid = min(VEC, width - col);
    floatV v = fma((load_vec(x + x_off + i, valid) - m) * s, g, b);
    if (residual) v += load_vec(residual + residual_off + i, valid);
    if (relu) v = fmax(v, (floatV)0.0f);
    store_vec(v, out + out_off + i, valid);
  }
}

// Per channel, from sum_dy = sum(dy) and sum_dyxmu = sum(dy * (x - mean)) over the channel:
// dgamma and dbeta (when affine), and the coefficients of
//   dx = a * (dy - b - (x - mean) * k)
// into coef ([3, C]: a, b, k). Train mode: a = gamma * inv_std, b = mean(dy),
// k = inv_std^2 * mean(dy * (x - mean)); eval mode (fixed statistics): b = k = 0.
__kernel void bn_backward_params(const int C, const int train, const float inv_count, const int affine,
                                 __global const float* sum_dy, const int sdy_off, __global const float* sum_dyxmu,
                                 const int sdyxmu_off, __global const float* inv_std, const int inv_off,
                                 __global const float* gamma, const int gamma_off, __global float* dgamma,
                                 const int dgamma_off, __global float* dbeta, const int dbeta_off,
                                 __global float* coef, const int coef_off) {
  const int c = get_global_id(0);
  if (c >= C) return;
  const float s = inv_std[inv_off + c];
  const float sdy = sum_dy[sdy_off + c], sdyxmu = sum_dyxmu[sdyxmu_off + c];
  if (affine) {
    dgamma[dgamma_off + c] = sdyxmu * s;
    dbeta[dbeta_off + c] = sdy;
  }
  coef += coef_off;
  coef[c] = affine ? gamma[gamma_off + c] * s : s;
  coef[C + c] = train ? sdy * inv_count : 0.0f;
  coef[2 * C + c] = train ? s * s * (sdyxmu * inv_count) : 0.0f;
}

__kernel void bn_backward_dx(const int width, const int rows, const int C, const int planes,
                             __global const float* dy, const int dy_off, __global const float* x, const int x_off,
                             __global const float* mean, const int mean_off, __global const float* coef,
                             const int coef_off, __global float* dx, const int dx_off) {
  const int row = planes ? get_global_id(1) : get_global_id(1) * ROWS_PER_ITEM;
  const int lane_col = planes ? 0 : get_global_id(0) * VEC;
  if (row >= rows || lane_col >= width) return;
  coef += coef_off;
  const int valid_lanes = min(VEC, width - lane_col);  // per-channel values, as in bn_forward
  const floatV m = per_channel(mean + mean_off, row, lane_col, C, planes, valid_lanes);
  const floatV a = per_channel(coef, row, lane_col, C, planes, valid_lanes);
  const floatV b = per_channel(coef + C, row, lane_col, C, planes, valid_lanes);
  const floatV k = per_channel(coef + 2 * C, row, lane_col, C, planes, valid_lanes);
  for (int t = 0; t < ROWS_PER_ITEM; ++t) {
    const int r = planes ? row : row + t, col = planes ? plane_column(t) : lane_col;
    if (r >= rows || col >= width) break;
    const int i = r * width + col, valid = min(VEC, width - col);
    const floatV xmu = load_vec(x + x_off + i, valid) - m;
    store_vec(a * (load_vec(dy + dy_off + i, valid) - b - xmu * k), dx + dx_off + i, valid);
  }
}

// Batch normalisation over a tensor seen as [outer, C, inner] (see kernels/reduce.cl): NCHW
// images, or row-major [R, C] ray batches (inner = 1). The statistics come from the
// reductions of reduce.cl; these kernels are the per-channel steps and the elementwise passes.
//
// Elementwise kernels see the data as `rows` contiguous rows of `width` floats; work-item
// (i, j) takes the VEC floats from column i * VEC in each of rows [j * ROWS_PER_ITEM, ...).
// Rows layout: a row is one ray and the lanes are channels i * VEC, ...; planes layout: a row
// is one (image, channel) plane of HW floats, all of channel row % C.
#include "vector_io.cl"
#ifndef ROWS_PER_ITEM
#define ROWS_PER_ITEM 16
#endif

// The per-channel values p[c] of the VEC lanes at (row, col).
floatV per_channel(__global const float* p, const int row, const int col, const int C, const int planes,
                   const int valid) {
  return planes ? (floatV)(p[row % C]) : load_vec(p + col, valid);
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
  const int col = get_global_id(0) * VEC, r0 = get_global_id(1) * ROWS_PER_ITEM;
  if (col >= width || r0 >= rows) return;
  const int valid = min(VEC, width - col), r1 = min(rows, r0 + ROWS_PER_ITEM);
  // Per-channel values of the lanes: loaded once in the rows layout, per plane otherwise.
  floatV m = 0.0f, s = 0.0f, g = 1.0f, b = 0.0f;
  for (int r = r0; r < r1; ++r) {
    if (planes || r == r0) {
      m = per_channel(mean + mean_off, r, col, C, planes, valid);
      s = per_channel(inv_std + inv_off, r, col, C, planes, valid);
      if (affine) {
        g = per_channel(gamma + gamma_off, r, col, C, planes, valid);
        b = per_channel(beta + beta_off, r, col, C, planes, valid);
      }
    }
    const int i = r * width + col;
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
  const int col = get_global_id(0) * VEC, r0 = get_global_id(1) * ROWS_PER_ITEM;
  if (col >= width || r0 >= rows) return;
  const int valid = min(VEC, width - col), r1 = min(rows, r0 + ROWS_PER_ITEM);
  coef += coef_off;
  floatV m = 0.0f, a = 0.0f, b = 0.0f, k = 0.0f;  // per-channel values, as in bn_forward
  for (int r = r0; r < r1; ++r) {
    if (planes || r == r0) {
      m = per_channel(mean + mean_off, r, col, C, planes, valid);
      a = per_channel(coef, r, col, C, planes, valid);
      b = per_channel(coef + C, r, col, C, planes, valid);
      k = per_channel(coef + 2 * C, r, col, C, planes, valid);
    }
    const int i = r * width + col;
    const floatV xmu = load_vec(x + x_off + i, valid) - m;
    store_vec(a * (load_vec(dy + dy_off + i, valid) - b - xmu * k), dx + dx_off + i, valid);
  }
}

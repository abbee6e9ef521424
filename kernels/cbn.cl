// Conditional batch norm of the decoder: x is [B * T, C] row-major (T rays of each of B
// images), normalised per channel with statistics over all B * T rays (kernels/reduce.cl,
// kernels/batchnorm.cl), then scaled and shifted per image:
//   out[b, t, c] = act(gamma[b, c] * xhat[b, t, c] + beta[b, c]), act = ReLU when relu != 0.
// Elementwise kernels: work-item (i, j) takes the VEC channels from i * VEC in each of rows
// [j * ROWS_PER_ITEM, ...), like kernels/batchnorm.cl.
#include "vector_io.cl"
#ifndef ROWS_PER_ITEM
#define ROWS_PER_ITEM 64
#endif

// The pre-activation; forward and backward share it, so backward's ReLU mask is exactly the
// set of outputs forward made positive.
floatV cbn_pre(const floatV x, const floatV mean, const floatV inv_std, const floatV gamma, const floatV beta) {
  return fma((x - mean) * inv_std, gamma, beta);
}

// out is row-major [R, C], or with panel_width > 0 (a multiple of VEC dividing C) the panels a
// GEMM reads op(B) from: element (r, c) at (c / panel_width) * R * panel_width + r *
// panel_width + c % panel_width.
__kernel void cbn_forward(const int R, const int C, const int T, const int relu, __global const float* x,
                          const int x_off, __global const float* mean, const int mean_off,
                          __global const float* inv_std, const int inv_off, __global const float* gamma,
                          const int gamma_off, __global const float* beta, const int beta_off, const int panel_width,
                          __global float* out, const int out_off) {
  const int c = get_global_id(0) * VEC, r0 = get_global_id(1) * ROWS_PER_ITEM;
  if (c >= C || r0 >= R) return;
  const int valid = min(VEC, C - c), r1 = min(R, r0 + ROWS_PER_ITEM);
  const floatV m = load_vec(mean + mean_off + c, valid), s = load_vec(inv_std + inv_off + c, valid);
  // Where row r's lanes go: at r * out_ld + c of the row-major matrix or of the lanes' panel.
  const int out_ld = panel_width ? panel_width : C;
  __global float* out_c = out + out_off + (panel_width ? (c / panel_width) * R * panel_width + c % panel_width : c);
  for (int r = r0; r < r1; ++r) {
    const int gb = (r / T) * C + c;  // (image, channel) of the lanes
    floatV v = cbn_pre(load_vec(x + x_off + r * C + c, valid), m, s, load_vec(gamma + gamma_off + gb, valid),
                       load_vec(beta + beta_off + gb, valid));
    if (relu) v = fmax(v, 0.0f);
    store_vec(v, out_c + r * out_ld, valid);
  }
}

// dout, zeroed where forward's ReLU was inactive.
floatV cbn_grad(__global const float* dout, __global const float* x, const int i, const int valid, const floatV m,
                const floatV s, const floatV g, const floatV b, const int relu) {
  const floatV d = load_vec(dout + i, valid);
  if (!relu) return d;
  return select((floatV)(0.0f), d, cbn_pre(load_vec(x + i, valid), m, s, g, b) > 0.0f);
}

// First pass of dbeta[b, c] = sum_t g and sum_t g * (x - mean[c]) (g = dout through the ReLU):
// work-item (i, p, b) sums rows [p * rows_per_block, ...) of image b into partial p of two
// [parts, B * C] arrays, finished by merge_sums (core/ops/reduce.hpp).
__kernel void cbn_backward_partial(const int B, const int C, const int T, const int rows_per_block, const int parts,
                                   const int relu, __global const float* dout, const int dout_off,
                                   __global const float* x, const int x_off, __global const float* mean,
                                   const int mean_off, __global const float* inv_std, const int inv_off,
                                   __global const float* gamma, const int gamma_off, __global const float* beta,
                                   const int beta_off, __global float* part, const int part_off) {
  const int c = get_global_id(0) * VEC, p = get_global_id(1), b = get_global_id(2);
  if (c >= C || p >= parts || b >= B) return;
  const int valid = min(VEC, C - c);
  const int t0 = p * rows_per_block, t1 = min(T, t0 + rows_per_block);
  const int gb = b * C + c;
  const floatV m = load_vec(mean + mean_off + c, valid), s = load_vec(inv_std + inv_off + c, valid);
  const floatV g = load_vec(gamma + gamma_off + gb, valid), be = load_vec(beta + beta_off + gb, valid);
  floatV sg = 0.0f, sgx = 0.0f;
  for (int t = t0; t < t1; ++t) {
    const int i = (b * T + t) * C + c;
    const floatV d = cbn_grad(dout + dout_off, x + x_off, i, valid, m, s, g, be, relu);
    sg += d;
    sgx = fma(d, load_vec(x + x_off + i, valid) - m, sgx);
  }
  store_vec(sg, part + part_off + p * B * C + gb, valid);
  store_vec(sgx, part + part_off + (parts + p) * B * C + gb, valid);
}

// Per channel: dgamma[b, c] (holding sum_t g * (x - mean) on entry) becomes sum_t g * xhat,
// and coef ([2, C]) gets the batch-statistics terms of
//   dx = inv_std * (gamma[b, c] * g - k1 - xhat * k2),
// k1 = mean over all rows of gamma * g, k2 = mean of gamma * g * xhat (train), 0 (eval).
// Images are visited in order, so the sums are deterministic.
__kernel void cbn_backward_params(const int B, const int C, const int train, const float inv_count,
                                  __global const float* inv_std, const int inv_off, __global const float* gamma,
                                  const int gamma_off, __global float* dgamma, const int dgamma_off,
                                  __global const float* dbeta, const int dbeta_off, __global float* coef,
                                  const int coef_off) {
  const int c = get_global_id(0);
  if (c >= C) return;
  const float s = inv_std[inv_off + c];
  float k1 = 0.0f, k2 = 0.0f;
  for (int b = 0; b < B; ++b) {
    const int j = b * C + c;
    const float dg = dgamma[dgamma_off + j] * s;
    dgamma[dgamma_off + j] = dg;
    k1 = fma(gamma[gamma_off + j], dbeta[dbeta_off + j], k1);
    k2 = fma(gamma[gamma_off + j], dg, k2);
  }
  coef[coef_off + c] = train ? k1 * inv_count : 0.0f;
  coef[coef_off + C + c] = train ? k2 * inv_count : 0.0f;
}

// dx = the gradient, or dx + the gradient when add_to_dx.
__kernel void cbn_backward_dx(const int R, const int C, const int T, const int relu, __global const float* dout,
                              const int dout_off, __global const float* x, const int x_off,
                              __global const float* mean, const int mean_off, __global const float* inv_std,
                              const int inv_off, __global const float* gamma, const int gamma_off,
                              __global const float* beta, const int beta_off, __global const float* coef,
                              const int coef_off, const int add_to_dx, __global float* dx, const int dx_off) {
  const int c = get_global_id(0) * VEC, r0 = get_global_id(1) * ROWS_PER_ITEM;
  if (c >= C || r0 >= R) return;
  const int valid = min(VEC, C - c), r1 = min(R, r0 + ROWS_PER_ITEM);
  const floatV m = load_vec(mean + mean_off + c, valid), s = load_vec(inv_std + inv_off + c, valid);
  const floatV k1 = load_vec(coef + coef_off + c, valid), k2 = load_vec(coef + coef_off + C + c, valid);
  for (int r = r0; r < r1; ++r) {
    const int gb = (r / T) * C + c, i = r * C + c;
    const floatV g = load_vec(gamma + gamma_off + gb, valid);
    const floatV be = load_vec(beta + beta_off + gb, valid);
    const floatV d = cbn_grad(dout + dout_off, x + x_off, i, valid, m, s, g, be, relu);
    const floatV xhat = (load_vec(x + x_off + i, valid) - m) * s;
    floatV v = s * (g * d - k1 - xhat * k2);
    if (add_to_dx) v += load_vec(dx + dx_off + i, valid);
    store_vec(v, dx + dx_off + i, valid);
  }
}

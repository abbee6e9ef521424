// The bias of a conv2d, NCHW, fp32; one program for every kernel size and stride (none of it
// depends on them), so a convolution that needs no im2col (1x1, stride 1) builds no other.
//   conv2d_bias_fill: y[n][c][p] = bias[c] + residual[n][c][p], each term optional (the GEMM
//                     then accumulates onto it); residual may be y itself
//   conv2d_bias_grad: db[c] = sum over n, p of dy[n][c][p], one work-group per channel, in a
//                     fixed order: no atomics, bitwise-reproducible results.

#include "vector_io.cl"

#ifndef BIAS_GRAD_LOCAL
#define BIAS_GRAD_LOCAL 64  // work-group size of conv2d_bias_grad; a power of two
#endif

// Work-item (b, c, n) fills pixels [VEC * b, VEC * b + VEC) of channel c of image n (vector_io.cl).
// A null bias or residual is left out.
__kernel void conv2d_bias_fill(const int C, const int P, __global const float* bias, const int bias_off,
                               __global const float* residual, const int residual_off, __global float* y,
                               const int y_off) {
  const int p0 = get_global_id(0) * VEC;
  const int c = get_global_id(1);
  const int n = get_global_id(2);
  if (p0 >= P || c >= C) return;
  const int at = (n * C + c) * P + p0;
  floatV v = (floatV)(bias ? bias[bias_off + c] : 0.0f);
  if (residual) v += load_vec(residual + residual_off + at, P - p0);
  store_vec(v, y + y_off + at, P - p0);
}

// Each lane sums every BIAS_GRAD_LOCAL-th value of the channel, then a tree reduction in local memory.
__kernel __attribute__((reqd_work_group_size(BIAS_GRAD_LOCAL, 1, 1))) void conv2d_bias_grad(
    const int N, const int C, const int P, __global const float* dy, const int dy_off, __global float* db,
    const int db_off) {
  __local float partial[BIAS_GRAD_LOCAL];
  const int lane = get_local_id(0);
  const int c = get_group_id(1);
  float acc = 0.0f;
  for (int n = 0; n < N; ++n)
    for (int p = lane; p < P; p += BIAS_GRAD_LOCAL) acc += dy[dy_off + (n * C + c) * P + p];
  partial[lane] = acc;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int s = BIAS_GRAD_LOCAL / 2; s > 0; s >>= 1) {
    if (lane < s) partial[lane] += partial[lane + s];
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (lane == 0) db[db_off + c] = partial[0];
}

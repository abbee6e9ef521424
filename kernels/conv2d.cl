// Conv2d helpers around GEMM, NCHW, fp32. The convolution itself is a GEMM over the column
// matrix col[n][r][p], r = (c * KH + kh) * KW + kw, p = oh * OW + ow, which holds the input
// pixel under kernel tap (kh, kw) of output pixel p (zero where it falls into the padding).
//   im2col:           x -> col (one work-item per col element)
//   col2im:           col -> dx as a gather: each input pixel sums its taps in (kh, kw) order
//   conv2d_bias_fill: y[n][c][p] = bias[c] (the GEMM then accumulates onto it)
//   conv2d_bias_grad: db[c] = sum over n, p of dy[n][c][p], one work-group per channel
// All sums run in a fixed order: no atomics, bitwise-reproducible results.

#ifndef BIAS_GRAD_LOCAL
#define BIAS_GRAD_LOCAL 64  // work-group size of conv2d_bias_grad; a power of two
#endif

__kernel void im2col(const int C, const int H, const int W, const int KH, const int KW, const int stride,
                     const int pad, const int OH, const int OW, __global const float* x, const int x_off,
                     __global float* col, const int col_off) {
  const int p = get_global_id(0);
  const int r = get_global_id(1);
  const int n = get_global_id(2);
  const int P = OH * OW;
  const int R = C * KH * KW;
  if (p >= P || r >= R) return;
  const int kw = r % KW;
  const int kh = (r / KW) % KH;
  const int c = r / (KW * KH);
  const int h = (p / OW) * stride - pad + kh;
  const int w = (p % OW) * stride - pad + kw;
  float v = 0.0f;
  if (h >= 0 && h < H && w >= 0 && w < W) v = x[x_off + ((n * C + c) * H + h) * W + w];
  col[col_off + (n * R + r) * P + p] = v;
}

__kernel void col2im(const int C, const int H, const int W, const int KH, const int KW, const int stride,
                     const int pad, const int OH, const int OW, __global const float* col, const int col_off,
                     __global float* dx, const int dx_off) {
  const int hw = get_global_id(0);
  const int c = get_global_id(1);
  const int n = get_global_id(2);
  if (hw >= H * W || c >= C) return;
  const int h = hw / W, w = hw % W;
  const int P = OH * OW;
  __global const float* src = col + col_off + (n * C + c) * KH * KW * P;
  float acc = 0.0f;
  for (int kh = 0; kh < KH; ++kh) {
    const int sh = h + pad - kh;  // = oh * stride for the output row that reads (h, w) through tap kh
    if (sh < 0 || sh % stride != 0 || sh / stride >= OH) continue;
    for (int kw = 0; kw < KW; ++kw) {
      const int sw = w + pad - kw;
      if (sw < 0 || sw % stride != 0 || sw / stride >= OW) continue;
      acc += src[(kh * KW + kw) * P + (sh / stride) * OW + sw / stride];
    }
  }
  dx[dx_off + (n * C + c) * H * W + hw] = acc;
}

__kernel void conv2d_bias_fill(const int C, const int P, __global const float* bias, const int bias_off,
                               __global float* y, const int y_off) {
  const int p = get_global_id(0);
  const int c = get_global_id(1);
  const int n = get_global_id(2);
  if (p >= P || c >= C) return;
  y[y_off + (n * C + c) * P + p] = bias[bias_off + c];
}

// Each lane sums a strided slice of the channel, then a tree reduction in local memory.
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

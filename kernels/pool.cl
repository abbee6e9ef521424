// Pooling, NCHW, fp32.
//   maxpool2d_forward:  y = max over each window (padding never wins), and the index
//                       h * W + w of the winner within its input plane (the first maximum in
//                       row-major window order; a NaN wins, as in PyTorch)
//   maxpool2d_backward: a gather: each input pixel sums dy over the windows whose winner it
//                       is, in (oh, ow) order; no atomics
//   global_avgpool_forward / _backward: mean over H * W, and its broadcast gradient
// Fixed summation orders: bitwise-reproducible results.

// The window size, stride and padding are compile-time constants (one program per pooling
// geometry), so the window loops unroll and vectorise across output pixels.
#ifndef POOL_K
#define POOL_K 3
#endif
#ifndef POOL_STRIDE
#define POOL_STRIDE 2
#endif
#ifndef POOL_PAD
#define POOL_PAD 1
#endif

__kernel void maxpool2d_forward(const int H, const int W, const int OH, const int OW, __global const float* x,
                                const int x_off, __global float* y, const int y_off, __global int* idx,
                                const int idx_off) {
  const int ow = get_global_id(0);
  const int oh = get_global_id(1);
  const int plane = get_global_id(2);  // n * C + c
  if (ow >= OW || oh >= OH) return;
  const int h0 = oh * POOL_STRIDE - POOL_PAD, w0 = ow * POOL_STRIDE - POOL_PAD;
  __global const float* src = x + x_off + plane * H * W;
  float best = 0.0f;
  int arg = -1;
#pragma unroll
  for (int kh = 0; kh < POOL_K; ++kh) {
    const int h = h0 + kh;
#pragma unroll
    for (int kw = 0; kw < POOL_K; ++kw) {
      const int w = w0 + kw;
      if (h >= 0 && h < H && w >= 0 && w < W) {
        const float v = src[h * W + w];
        if (arg < 0 || v > best || isnan(v)) {
          best = v;
          arg = h * W + w;
        }
      }
    }
  }
  const int out = (plane * OH + oh) * OW + ow;
  y[y_off + out] = best;
  idx[idx_off + out] = arg;
}

// At most ceil(K / stride) windows along each axis contain a given input row or column.
#define POOL_REACH ((POOL_K + POOL_STRIDE - 1) / POOL_STRIDE)

__kernel void maxpool2d_backward(const int H, const int W, const int OH, const int OW, __global const float* dy,
                                 const int dy_off, __global const int* idx, const int idx_off, __global float* dx,
                                 const int dx_off) {
  const int w = get_global_id(0);
  const int h = get_global_id(1);
  const int plane = get_global_id(2);
  if (w >= W || h >= H) return;
  const int hw = h * W + w;
  // Windows oh with oh * stride - pad <= h <= oh * stride - pad + K - 1 contain row h.
  const int oh_lo = max(0, (h + POOL_PAD - POOL_K + POOL_STRIDE) / POOL_STRIDE);
  const int oh_hi = min(OH - 1, (h + POOL_PAD) / POOL_STRIDE);
  const int ow_lo = max(0, (w + POOL_PAD - POOL_K + POOL_STRIDE) / POOL_STRIDE);
  const int ow_hi = min(OW - 1, (w + POOL_PAD) / POOL_STRIDE);
  const int base = plane * OH * OW;
  float acc = 0.0f;
#pragma unroll
  for (int i = 0; i < POOL_REACH; ++i) {
    const int oh = oh_lo + i;
#pragma unroll
    for (int j = 0; j < POOL_REACH; ++j) {
      const int ow = ow_lo + j;
      if (oh <= oh_hi && ow <= ow_hi && idx[idx_off + base + oh * OW + ow] == hw) acc += dy[dy_off + base + oh * OW + ow];
    }
  }
  dx[dx_off + plane * H * W + hw] = acc;
}

__kernel void global_avgpool_forward(const int planes, const int HW, __global const float* x, const int x_off,
                                     __global float* y, const int y_off) {
  const int plane = get_global_id(0);
  if (plane >= planes) return;
  __global const float* src = x + x_off + plane * HW;
  float acc = 0.0f;
  for (int i = 0; i < HW; ++i) acc += src[i];
  y[y_off + plane] = acc / (float)HW;
}

__kernel void global_avgpool_backward(const int planes, const int HW, __global const float* dy, const int dy_off,
                                      __global float* dx, const int dx_off) {
  const int hw = get_global_id(0);
  const int plane = get_global_id(1);
  if (hw >= HW || plane >= planes) return;
  dx[dx_off + plane * HW + hw] = dy[dy_off + plane] / (float)HW;
}

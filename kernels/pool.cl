// Pooling, NCHW, fp32.
//   maxpool2d_forward:  y = max over each window (padding never wins), and the index
//                       h * W + w of the winner within its input plane (the first maximum in
//                       row-major window order; a NaN wins, as in PyTorch)
//   maxpool2d_backward: a gather: each input pixel sums dy over the windows whose winner it
//                       is, in (oh, ow) order; no atomics
//   global_avgpool_forward / _backward: mean over H * W, and its broadcast gradient
// Fixed summation orders: bitwise-reproducible results.

__kernel void maxpool2d_forward(const int H, const int W, const int OH, const int OW, const int K, const int stride,
                                const int pad, __global const float* x, const int x_off, __global float* y,
                                const int y_off, __global int* idx, const int idx_off) {
  const int ow = get_global_id(0);
  const int oh = get_global_id(1);
  const int plane = get_global_id(2);  // n * C + c
  if (ow >= OW || oh >= OH) return;
  const int h0 = oh * stride - pad, w0 = ow * stride - pad;
  __global const float* src = x + x_off + plane * H * W;
  float best = 0.0f;
  int arg = -1;
  for (int h = max(h0, 0); h < min(h0 + K, H); ++h)
    for (int w = max(w0, 0); w < min(w0 + K, W); ++w) {
      const float v = src[h * W + w];
      if (arg < 0 || v > best || isnan(v)) {
        best = v;
        arg = h * W + w;
      }
    }
  const int out = (plane * OH + oh) * OW + ow;
  y[y_off + out] = best;
  idx[idx_off + out] = arg;
}

__kernel void maxpool2d_backward(const int H, const int W, const int OH, const int OW, const int K, const int stride,
                                 const int pad, __global const float* dy, const int dy_off, __global const int* idx,
                                 const int idx_off, __global float* dx, const int dx_off) {
  const int w = get_global_id(0);
  const int h = get_global_id(1);
  const int plane = get_global_id(2);
  if (w >= W || h >= H) return;
  const int hw = h * W + w;
  // Windows oh with oh * stride - pad <= h <= oh * stride - pad + K - 1 contain row h.
  const int oh_lo = max(0, (h + pad - K + stride) / stride), oh_hi = min(OH - 1, (h + pad) / stride);
  const int ow_lo = max(0, (w + pad - K + stride) / stride), ow_hi = min(OW - 1, (w + pad) / stride);
  const int base = plane * OH * OW;
  float acc = 0.0f;
  for (int oh = oh_lo; oh <= oh_hi; ++oh)
    for (int ow = ow_lo; ow <= ow_hi; ++ow)
      if (idx[idx_off + base + oh * OW + ow] == hw) acc += dy[dy_off + base + oh * OW + ow];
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

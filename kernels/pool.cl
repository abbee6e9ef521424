// Pooling, NCHW, fp32.
//   maxpool2d_forward:  y = max over each window (padding never wins), and the index
//                       h * W + w of the winner within its input plane (the first maximum in
//                       row-major window order; a NaN wins, as in PyTorch)
//   maxpool2d_backward: a gather: each input pixel sums dy over the windows whose winner it
//                       is, in (oh, ow) order; no atomics. Its epilogue (ResNet's stem): then
//                       + add, then 0 where relu_out is not positive, when those are not null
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

// The backward epilogue on one pixel's gradient g at offset i of the planes.
float backward_epilogue(float g, __global const float* add, __global const float* relu_out, const int i) {
  if (add) g += add[i];
  return relu_out && !(relu_out[i] > 0.0f) ? 0.0f : g;
}

__kernel void maxpool2d_backward(const int H, const int W, const int OH, const int OW, __global const float* dy,
                                 const int dy_off, __global const int* idx, const int idx_off,
                                 __global const float* add, const int add_off, __global const float* relu_out,
                                 const int relu_off, __global float* dx, const int dx_off) {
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
  const int i = plane * H * W + hw;
  dx[dx_off + i] = backward_epilogue(acc, add ? add + add_off : 0, relu_out ? relu_out + relu_off : 0, i);
}

#if POOL_K == 3 && POOL_STRIDE == 2 && POOL_PAD == 1
// ResNet's stem pool, vectorised: work-item (oh, plane) takes output row oh in runs of 8
// columns. Window ow reads input columns 2 ow - 1, 2 ow, 2 ow + 1: the even and odd lanes of
// two 16-float rows one column apart. Same winners and sums as the kernels above.

// The 16 floats of `row` from column c, with in[j] = -1 where column c + j is outside [0, W)
// (and the float 0 there).
float16 load_row16(__global const float* row, const int c, const int W, int16* in) {
  if (c >= 0 && c + 16 <= W) {
    *in = (int16)(-1);
    return vload16(0, row);
  }
  float t[16];
  int ok[16];
  for (int j = 0; j < 16; ++j) {
    ok[j] = c + j >= 0 && c + j < W ? -1 : 0;
    t[j] = ok[j] ? row[j] : 0.0f;
  }
  *in = vload16(0, ok);
  return vload16(0, t);
}

// One window tap of the 8 lanes: v at index `at` wins where it is inside the input and is
// the first, a larger or a NaN value (the rule of maxpool2d_forward).
void keep_max(float8* best, int8* arg, const float8 v, const int8 inside, const int8 at) {
  const int8 wins = inside & (*arg < 0 | v > *best | isnan(v));
  *best = select(*best, v, wins);
  *arg = select(*arg, at, wins);
}

__kernel void maxpool2d_forward_3x3s2(const int H, const int W, const int OH, const int OW, __global const float* x,
                                      const int x_off, __global float* y, const int y_off, __global int* idx,
                                      const int idx_off) {
  const int oh = get_global_id(0), plane = get_global_id(1);
  if (oh >= OH) return;
  __global const float* src = x + x_off + plane * H * W;
  const int8 lane = (int8)(0, 1, 2, 3, 4, 5, 6, 7);
  for (int ow0 = 0; ow0 < OW; ow0 += 8) {
    const int c0 = 2 * ow0 - 1;  // the first column of lane 0's window
    float8 best = 0.0f;
    int8 arg = -1;
    for (int kh = 0; kh < 3; ++kh) {
      const int h = 2 * oh - 1 + kh;
      if (h < 0 || h >= H) continue;
      int16 in_a, in_b;
      const float16 a = load_row16(src + h * W + c0, c0, W, &in_a);      // columns c0 + 0 .. 15
      const float16 b = load_row16(src + h * W + c0 + 1, c0 + 1, W, &in_b);  // c0 + 1 .. 16
      const int8 at = h * W + c0 + 2 * lane;  // the index of tap kw = 0
      keep_max(&best, &arg, a.even, in_a.even, at);
      keep_max(&best, &arg, a.odd, in_a.odd, at + 1);
      keep_max(&best, &arg, b.odd, in_b.odd, at + 2);
    }
    const int out = (plane * OH + oh) * OW + ow0;
    if (ow0 + 8 <= OW) {
      vstore8(best, 0, y + y_off + out);
      vstore8(arg, 0, idx + idx_off + out);
    } else {
      float tb[8];
      int ta[8];
      vstore8(best, 0, tb);
      vstore8(arg, 0, ta);
      for (int j = 0; ow0 + j < OW; ++j) {
        y[y_off + out + j] = tb[j];
        idx[idx_off + out + j] = ta[j];
      }
    }
  }
}

// acc plus the gradient that window row r (8 windows from ow0, and the 9th for the last odd
// column) sends to input row h, columns 2 ow0 ... 2 ow0 + 15 (even and odd lanes), in window
// order. Window ow reaches column 2 ow from itself only and 2 ow + 1 from itself and ow + 1.
void add_window_row(float8* even, float8* odd, __global const float* dy, __global const int* idx, const int ow0,
                    const int OW, const int hw0) {
  float8 d0, d1;
  int8 k0, k1;
  if (ow0 + 9 <= OW) {
    d0 = vload8(0, dy + ow0);
    d1 = vload8(0, dy + ow0 + 1);
    k0 = vload8(0, idx + ow0);
    k1 = vload8(0, idx + ow0 + 1);
  } else {
    float d[9];
    int k[9];
    for (int j = 0; j < 9; ++j) {
      const int inside = ow0 + j < OW;
      d[j] = inside ? dy[ow0 + j] : 0.0f;
      k[j] = inside ? idx[ow0 + j] : -1;  // -1 matches no pixel
    }
    d0 = vload8(0, d);
    d1 = vload8(0, d + 1);
    k0 = vload8(0, k);
    k1 = vload8(0, k + 1);
  }
  const int8 lane2 = 2 * (int8)(0, 1, 2, 3, 4, 5, 6, 7);
  *even = select(*even, *even + d0, k0 == hw0 + lane2);
  *odd = select(*odd, *odd + d0, k0 == hw0 + lane2 + 1);
  *odd = select(*odd, *odd + d1, k1 == hw0 + lane2 + 1);
}

__kernel void maxpool2d_backward_3x3s2(const int H, const int W, const int OH, const int OW, __global const float* dy,
                                       const int dy_off, __global const int* idx, const int idx_off,
                                       __global const float* add, const int add_off,
                                       __global const float* relu_out, const int relu_off, __global float* dx,
                                       const int dx_off) {
  const int oh = get_global_id(0), plane = get_global_id(1);
  if (oh >= OH) return;
  const int base = plane * OH * OW;
  // Input row 2 oh is in window row oh only; 2 oh + 1 in oh and oh + 1.
  for (int lower = 0; lower < 2; ++lower) {
    const int h = 2 * oh + lower;
    if (h >= H) break;
    const int row_off = plane * H * W + h * W;
    __global float* row = dx + dx_off + row_off;
    __global const float* add_row = add ? add + add_off + row_off : 0;
    __global const float* relu_row = relu_out ? relu_out + relu_off + row_off : 0;
    for (int ow0 = 0; ow0 < OW; ow0 += 8) {
      float8 even = 0.0f, odd = 0.0f;
      const int hw0 = h * W + 2 * ow0;
      for (int r = oh; r <= oh + lower && r < OH; ++r)
        add_window_row(&even, &odd, dy + dy_off + base + r * OW, idx + idx_off + base + r * OW, ow0, OW, hw0);
      float16 g = shuffle2(even, odd, (uint16)(0, 8, 1, 9, 2, 10, 3, 11, 4, 12, 5, 13, 6, 14, 7, 15));
      const int c = 2 * ow0;
      if (c + 16 <= W) {
        if (add_row) g += vload16(0, add_row + c);
        if (relu_row) g = select((float16)0.0f, g, vload16(0, relu_row + c) > (float16)0.0f);
        vstore16(g, 0, row + c);
      } else {
        float t[16];
        vstore16(g, 0, t);
        for (int j = 0; c + j < W; ++j) row[c + j] = backward_epilogue(t[j], add_row, relu_row, c + j);
      }
    }
  }
}
#endif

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

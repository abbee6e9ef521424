// Conv2d helpers around GEMM, NCHW, fp32. The convolution itself is a GEMM over the column
// matrix col[n][r][p], r = (c * KH + kh) * KW + kw, p = oh * OW + ow, which holds the input
// pixel under kernel tap (kh, kw) of output pixel p (zero where it falls into the padding).
//   im2col_panels:      x -> col, laid out as the panels the forward GEMM reads
//   im2col_rows:        x -> col^T (rows = output pixels), a strided 1x1 conv's weight gradient
//   im2col_rows_panels: x -> col^T (rows = output pixels) as the panels of the weight
//                       gradient's products, one per block of pixels of one image
//   col2im:             col -> dx as a gather: each input pixel sums its taps in (kh, kw) order
// (The bias kernels, which no kernel size changes, are in conv2d_bias.cl.)
// All sums run in a fixed order: no atomics, bitwise-reproducible results.

// The kernel size and stride are compile-time constants, so that the tap loops unroll and the
// stride arithmetic folds away (one program per conv geometry).
#ifndef KH
#define KH 3
#endif
#ifndef KW
#define KW 3
#endif
#ifndef STRIDE
#define STRIDE 1
#endif

// im2col straight into the GEMM's panel layout (core/ops/gemm.hpp: gemm_panel_layout):
// entry (r, p) of image n at n * image_stride + (p / width) * K * width + r * width + p % width,
// so the forward product reads it without a packing pass. The work-items of the last output
// pixel also zero the last panel's lanes past P.
__kernel void im2col_panels(const int C, const int H, const int W, const int pad, const int OH, const int OW,
                            const int width, const int image_stride, __global const float* x, const int x_off,
                            __global float* col, const int col_off) {
  const int ow = get_global_id(0);
  const int oh = get_global_id(1);
  const int nc = get_global_id(2);
  if (ow >= OW || oh >= OH) return;
  const int n = nc / C, c = nc % C, P = OH * OW, K = C * KH * KW, p = oh * OW + ow;
  __global const float* src = x + x_off + nc * H * W;
  __global float* image = col + col_off + n * image_stride;
  __global float* dst = image + (p / width) * K * width + c * KH * KW * width + p % width;
  for (int kh = 0; kh < KH; ++kh) {
    const int h = oh * STRIDE - pad + kh;
    for (int kw = 0; kw < KW; ++kw) {
      const int w = ow * STRIDE - pad + kw;
      dst[(kh * KW + kw) * width] = h >= 0 && h < H && w >= 0 && w < W ? src[h * W + w] : 0.0f;
    }
  }
  if (p == P - 1 && P % width != 0) {
    __global float* last = image + (P / width) * K * width + c * KH * KW * width;
    for (int t = 0; t < KH * KW; ++t)
      for (int q = P % width; q < width; ++q) last[t * width + q] = 0.0f;
  }
}

// The transpose of im2col, rows = output pixels: colT[n][p][c * KH * KW + kh * KW + kw], the B
// operand of a strided 1x1 conv's weight gradient dW = dy_n colT_n (the GEMM packs it). Work-item (ow, oh, n * C + c) writes its
// KH * KW contiguous entries (one work-item per entry, with its index arithmetic, was slower).
__kernel void im2col_rows(const int C, const int H, const int W, const int pad, const int OH, const int OW,
                          __global const float* x, const int x_off, __global float* col, const int col_off) {
  const int ow = get_global_id(0);
  const int oh = get_global_id(1);
  const int nc = get_global_id(2);
  if (ow >= OW || oh >= OH) return;
  const int n = nc / C, c = nc % C, P = OH * OW, K = C * KH * KW;
  __global const float* src = x + x_off + nc * H * W;
  __global float* dst = col + col_off + (n * P + oh * OW + ow) * K + c * KH * KW;
  for (int kh = 0; kh < KH; ++kh) {
    const int h = oh * STRIDE - pad + kh;
    for (int kw = 0; kw < KW; ++kw) {
      const int w = ow * STRIDE - pad + kw;
      dst[kh * KW + kw] = h >= 0 && h < H && w >= 0 && w < W ? src[h * W + w] : 0.0f;
    }
  }
}

// The transpose of im2col (rows = output pixels), cut into blocks of at most 2^depth_shift
// pixels of one image, each block in the GEMM's panel layout of its own (core/ops/gemm.hpp:
// gemm_panel_layout(rows of the block, K)): the B operands of the weight gradient's products
// dW += dy_block colT_block, read without a packing pass. A block starts at its first row
// (n * P + p0) times padded_k (K rounded up to whole panels) floats; entry (p, r) lies at
// (r / width) * rows * width + (p - p0) * width + r % width in it, width = 2^width_shift.
// Work-item (ow, oh, n * C + c) writes its KH * KW entries; those of the last channel also
// zero the last panel's lanes past K in their row.
__kernel void im2col_rows_panels(const int C, const int H, const int W, const int pad, const int OH, const int OW,
                                 const int width_shift, const int depth_shift, const int padded_k,
                                 __global const float* x, const int x_off, __global float* col, const int col_off) {
  const int ow = get_global_id(0);
  const int oh = get_global_id(1);
  const int nc = get_global_id(2);
  if (ow >= OW || oh >= OH) return;
  const int n = nc / C, c = nc % C, P = OH * OW, p = oh * OW + ow, width = 1 << width_shift;
  const int p0 = p >> depth_shift << depth_shift, rows = min(1 << depth_shift, P - p0);
  __global const float* src = x + x_off + nc * H * W;
  // The taps' entries r = c * KH * KW + t are consecutive lanes: the first found by shifts
  // (integer divisions, scalar on a CPU, cost more than the copy), the others step on.
  const int r0 = c * KH * KW;
  int q = r0 & (width - 1);
  __global float* dst = col + col_off + (n * P + p0) * padded_k + ((r0 >> width_shift) * rows + p - p0) * width;
  for (int kh = 0; kh < KH; ++kh) {
    const int h = oh * STRIDE - pad + kh;
    for (int kw = 0; kw < KW; ++kw) {
      const int w = ow * STRIDE - pad + kw;
      dst[q] = h >= 0 && h < H && w >= 0 && w < W ? src[h * W + w] : 0.0f;
      if (++q == width) {
        q = 0;
        dst += rows * width;
      }
    }
  }
  // dst and q now point just past lane K - 1 in the last channel's row.
  if (c == C - 1)
    for (; q > 0 && q < width; ++q) dst[q] = 0.0f;
}

// Work-item (w, h, n * C + c) sums the column entries that im2col copied from input pixel
// (h, w), taps in (kh, kw) order. Tap kh reads row h for output row oh = (h + pad - kh) / STRIDE
// when that divides exactly, so the taps step by the stride and oh steps down by one.
__kernel void col2im(const int H, const int W, const int pad, const int OH, const int OW, __global const float* col,
                     const int col_off, __global float* dx, const int dx_off) {
  const int w = get_global_id(0);
  const int h = get_global_id(1);
  const int nc = get_global_id(2);
  if (w >= W || h >= H) return;
  const int P = OH * OW;
  __global const float* src = col + col_off + nc * KH * KW * P;
  const int kh0 = (h + pad) % STRIDE, kw0 = (w + pad) % STRIDE;
  const int oh0 = (h + pad) / STRIDE, ow0 = (w + pad) / STRIDE;
  float acc = 0.0f;
  for (int kh = kh0, oh = oh0; kh < KH; kh += STRIDE, --oh) {
    if (oh < 0 || oh >= OH) continue;
    for (int kw = kw0, ow = ow0; kw < KW; kw += STRIDE, --ow)
      if (ow >= 0 && ow < OW) acc += src[(kh * KW + kw) * P + oh * OW + ow];
  }
  dx[dx_off + (nc * H + h) * W + w] = acc;
}

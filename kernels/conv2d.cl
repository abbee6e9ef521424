// Conv2d helpers around GEMM, NCHW, fp32. The convolution itself is a GEMM over the column
// matrix col[n][r][p], r = (c * KH + kh) * KW + kw, p = oh * OW + ow, which holds the input
// pixel under kernel tap (kh, kw) of output pixel p (zero where it falls into the padding).
//   im2col_panels:      x -> col, laid out as the panels the forward GEMM reads
//   im2col_rows:        x -> col^T (rows = output pixels), a strided 1x1 conv's weight gradient
//   im2col_rows_panels: x -> col^T (rows = output pixels) as the panels of the weight
//                       gradient's products, one per block of pixels of one image
//   col2im:             col -> dx as a gather: each input pixel sums its taps in (kh, kw) order
//   flip_weights:       W [Cout, Cin, KH, KW] -> W' [Cin, Cout, KH, KW], each kernel turned by
//                       180 degrees: a stride-1 data gradient as a forward convolution of dy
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
// so the forward product reads it without a packing pass. Work-item (j, c, n) writes panel
// j's rows of channel c's taps r = c * KH * KW + kh * KW + kw: KH * KW runs of `width`
// consecutive floats, one output row's pixels at a time (for stride 1, a contiguous run of an
// input row), zeros past P. PoCL does not vectorise across work-items, so a work-item per
// output pixel stored a float per panel row and paid its index divisions for KH * KW floats
// (one work-item per entry was slower still); here the divisions are per KH * KW * width floats.
__kernel void im2col_panels(const int C, const int H, const int W, const int pad, const int OH, const int OW,
                            const int width, const int image_stride, __global const float* x, const int x_off,
                            __global float* col, const int col_off) {
  const int j = get_global_id(0);
  const int c = get_global_id(1);
  const int n = get_global_id(2);
  const int P = OH * OW, K = C * KH * KW;
  if (j * width >= P || c >= C) return;
  __global const float* src = x + x_off + (n * C + c) * H * W;
  __global float* dst = col + col_off + n * image_stride + j * K * width + c * KH * KW * width;
  // Lanes [l, l + run) are the pixels (oh, ow ...) of one output row, or past P (oh = OH).
  int oh = j * width / OW, ow = j * width - oh * OW;
  for (int l = 0; l < width;) {
    const int run = oh < OH ? min(width - l, OW - ow) : width - l;
    for (int kh = 0; kh < KH; ++kh) {
      const int h = oh * STRIDE - pad + kh;
      const bool row_inside = oh < OH && h >= 0 && h < H;
      for (int kw = 0; kw < KW; ++kw) {
        __global float* out = dst + (kh * KW + kw) * width + l;
        const int w0 = ow * STRIDE - pad + kw;
        for (int i = 0; i < run; ++i) {
          const int w = w0 + i * STRIDE;
          out[i] = row_inside && w >= 0 && w < W ? src[h * W + w] : 0.0f;
        }
      }
    }
    l += run;
    ++oh;
    ow = 0;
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

// The transpose of im2col (rows = output pixels, image n's pixel p at row n * P + p), cut
// into blocks of at most 2^depth_shift rows of one range of `span` rows (one image, P, or
// several), each block in the GEMM's panel layout of its own (core/ops/gemm.hpp:
// gemm_panel_layout(rows of the block, K)): the B operands of the weight gradient's products
// dW += dy_block colT_block, read without a packing pass. A block starts at its first row q0
// times padded_k (K rounded up to whole panels) floats; entry (q, r) lies at
// (r / width) * rows * width + (q - q0) * width + r % width in it, width = 2^width_shift.
// Work-item (oh, j, n) writes panel j's lanes r = j * width + l (tap (kh, kw) of channel c,
// stepped on from the first lane's; divisions, scalar on a CPU, cost more than the copy) in
// the rows of output row oh, which lie in one block or two: along each lane, the row's pixels
// read a run of one input row (every STRIDE-th float). PoCL does not vectorise across
// work-items: a work-item per output pixel paid its index divisions for KH * KW entries and
// was slower, one work-item per entry slower still. Lanes past K hold zeros.
__kernel void im2col_rows_panels(const int C, const int H, const int W, const int pad, const int OH, const int OW,
                                 const int width_shift, const int depth_shift, const int padded_k, const int span,
                                 __global const float* x, const int x_off, __global float* col, const int col_off) {
  const int oh = get_global_id(0);
  const int j = get_global_id(1);
  const int n = get_global_id(2);
  const int width = 1 << width_shift, P = OH * OW, K = C * KH * KW;
  if (oh >= OH || j >= padded_k >> width_shift) return;
  __global const float* image = x + x_off + n * C * H * W;
  const int range = n * P / span * span;  // the first row of image n's range
  for (int p = oh * OW, row_end = p + OW; p < row_end;) {
    // The pixels [p, end) of this row in the block of q0 (rows counted from the range's first).
    const int q = n * P + p - range;
    const int q0 = q >> depth_shift << depth_shift, rows = min(1 << depth_shift, span - q0);
    const int end = min(row_end, p + q0 + rows - q), ow0 = p - oh * OW;
    __global float* out = col + col_off + (range + q0) * padded_k + (j * rows + q - q0) * width;
    const int r0 = j * width;
    int c = r0 / (KH * KW), kh = r0 % (KH * KW) / KW, kw = r0 % KW;
    for (int l = 0; l < width; ++l, ++out) {
      const int h = oh * STRIDE - pad + kh;
      // Pixels [lo, hi) of the run read inside the input row (w = (ow0 + i) * STRIDE - pad + kw
      // in [0, W)), the others padding; none where the lane is past K or its row is padding.
      const int len = end - p, first_ow = pad > kw ? (pad - kw + STRIDE - 1) / STRIDE : 0;
      const int end_ow = W + pad > kw ? (W + pad - kw + STRIDE - 1) / STRIDE : 0;
      const bool live = r0 + l < K && h >= 0 && h < H;
      const int lo = live ? clamp(first_ow - ow0, 0, len) : len, hi = live ? clamp(end_ow - ow0, lo, len) : len;
      const int first = (c * H + h) * W + ow0 * STRIDE - pad + kw;  // pixel i reads image[first + i * STRIDE]
      for (int i = 0; i < lo; ++i) out[i * width] = 0.0f;
      for (int i = lo; i < hi; ++i) out[i * width] = image[first + i * STRIDE];
      for (int i = hi; i < len; ++i) out[i * width] = 0.0f;
      if (++kw == KW) {
        kw = 0;
        if (++kh == KH) {
          kh = 0;
          ++c;
        }
      }
    }
    p = end;
  }
}

// Work-item (h, n * C + c) sums, for each input pixel (h, w) of its row, the column entries
// that im2col copied from it, taps in (kh, kw) order (the order of the loops below: each
// pixel's sum gets its terms in that order whatever runs inside). Tap kh reads row h for
// output row oh = (h + pad - kh) / STRIDE when that divides exactly, and tap kw reads input
// column w for output column ow = (w + pad - kw) / STRIDE likewise: along the row, every
// STRIDE-th pixel from the first that divides, ow stepping by one (a run of a column-matrix
// row). The row is summed COL2IM_RUN pixels at a time in private memory. PoCL does not
// vectorise across work-items: a work-item per input pixel paid its index arithmetic for
// each KH * KW sum and was slower.
#define COL2IM_RUN 64
__kernel void col2im(const int H, const int W, const int pad, const int OH, const int OW, __global const float* col,
                     const int col_off, __global float* dx, const int dx_off) {
  const int h = get_global_id(0);
  const int nc = get_global_id(1);
  if (h >= H) return;
  const int P = OH * OW;
  __global const float* src = col + col_off + nc * KH * KW * P;
  __global float* row = dx + dx_off + (nc * H + h) * W;
  for (int w0 = 0; w0 < W; w0 += COL2IM_RUN) {
    const int run = min(COL2IM_RUN, W - w0);
    float acc[COL2IM_RUN];
    for (int i = 0; i < run; ++i) acc[i] = 0.0f;
    for (int kh = 0; kh < KH; ++kh) {
      const int oh_stride = h + pad - kh;  // oh * STRIDE
      if (oh_stride < 0 || oh_stride % STRIDE != 0 || oh_stride / STRIDE >= OH) continue;
      for (int kw = 0; kw < KW; ++kw) {
        __global const float* taps = src + (kh * KW + kw) * P + oh_stride / STRIDE * OW;
        // The first i whose w0 + i + pad - kw (= ow * STRIDE) is a non-negative multiple of STRIDE.
        const int ow_stride = w0 + pad - kw;
        int i = ow_stride < 0 ? -ow_stride : (STRIDE - ow_stride % STRIDE) % STRIDE;
        for (int ow = (ow_stride + i) / STRIDE; i < run && ow < OW; i += STRIDE, ++ow) acc[i] += taps[ow];
      }
    }
    for (int i = 0; i < run; ++i) row[w0 + i] = acc[i];
  }
}

// W'[ci][co][kh][kw] = W[co][ci][KH - 1 - kh][KW - 1 - kw]: with it, a stride-1 convolution's
// data gradient dx = conv(dy, W') at padding KH - 1 - pad, the forward path. Work-item
// (j, ci) writes the `run` kernels co = j * run ... of row ci, one contiguous run of W' (one
// work-item per kernel paid its index arithmetic per KH * KW floats and took 1.4x the time).
__kernel void flip_weights(const int Cout, const int Cin, const int run, __global const float* w, const int w_off,
                           __global float* flipped, const int flipped_off) {
  const int co0 = get_global_id(0) * run;
  const int ci = get_global_id(1);
  if (co0 >= Cout || ci >= Cin) return;
  __global const float* src = w + w_off + (co0 * Cin + ci) * KH * KW;
  __global float* dst = flipped + flipped_off + (ci * Cout + co0) * KH * KW;
  for (int co = co0; co < min(Cout, co0 + run); ++co, src += Cin * KH * KW, dst += KH * KW)
    for (int t = 0; t < KH * KW; ++t) dst[t] = src[KH * KW - 1 - t];
}

// 3x3 stride-1 convolution by Winograd's minimal filtering F(4x4, 3x3), NCHW, fp32 (Lavin and
// Gray, "Fast Algorithms for Convolutional Neural Networks", 2016; interpolation points 0, 1,
// -1, 2, -2 and infinity). Each 4x4 block of output pixels (a tile) comes from the 6x6 input
// patch d under it:
//   y = A^T [ sum over ci of (G g G^T) .* (B^T d B) ] A,
//   B^T = [4  0 -5  0 1 0;      G = [ 1/4     0    0;      A^T = [1 1  1 1  1 0;
//          0 -4 -4  1 1 0;            -1/6 -1/6 -1/6;             0 1 -1 2 -2 0;
//          0  4 -4 -1 1 0;            -1/6  1/6 -1/6;             0 1  1 4  4 0;
//          0 -2 -1  2 1 0;            1/24 1/12  1/6;             0 1 -1 8 -8 1].
//          0  2 -1 -2 1 0;            1/24 -1/12 1/6;
//          0  4  0 -5 0 1],              0    0    1],
// The sum over channels of element e = 6 * i + j of the 6x6 transformed tiles is a GEMM,
// M_e [Cout, T] = U_e [Cout, Cin] x V_e [Cin, T]: 36 products of depth Cin for 16 output pixels
// a tile, 4x fewer multiply-adds than im2col's (F(2x2, 3x3) in conv2d_winograd.cl: 2.25x). The
// price is rounding: the transforms' entries run from 1/24 to 8, so results differ from the
// direct convolution's by a few times F(2x2, 3x3)'s error (about 1e-5 relative at the
// network's sizes).
//   winograd4_weights: W [Cout, Cin, 3, 3] -> U_e [Cout, Cin], or the same for W' (each kernel
//                      turned by 180 degrees, Cin and Cout swapped: a data gradient)
//   winograd4_input:   x -> V_e in the GEMM's panel layout (core/ops/gemm.hpp), zero past T
//   winograd4_output:  M_e -> y = A^T m A (+ bias, + residual, ReLU), the pixels of each tile
//                      that lie inside the output
// and the weight gradient's dU_e = dM_e V_e^T, dM = A dY A^T, dW = G^T dU G:
//   winograd4_input_by_channel, winograd4_dy, winograd4_weights_grad.
// The layouts and work-items are conv2d_winograd.cl's with 36 elements: 16 neighbouring tiles
// (or input channels) as float16 lanes, element e of V and M e * e_stride floats after element
// 0, U stored [Cout][36][u_row]. Every value is a fixed formula of its inputs and the GEMM sums
// in a fixed order: no atomics, bitwise-reproducible results.

#define VEC 16  // load_vec and store_vec (vector_io.cl) on the float16 lanes
#include "vector_io.cl"
#include "winograd_tiles.h"

// r = B^T d for the 6 values d of a column (or, applied again, of a row) of a patch.
void input_transform6(const float16 d[6], float16 r[6]) {
  r[0] = 4.0f * d[0] - 5.0f * d[2] + d[4];
  r[1] = (d[3] + d[4]) - 4.0f * (d[1] + d[2]);
  r[2] = (d[4] - d[3]) + 4.0f * (d[1] - d[2]);
  r[3] = (d[4] - d[2]) + 2.0f * (d[3] - d[1]);
  r[4] = (d[4] - d[2]) - 2.0f * (d[3] - d[1]);
  r[5] = 4.0f * d[1] - 5.0f * d[3] + d[5];
}

// s = A^T m for the 6 values m of a column (or of a row) of a transformed product.
void output_transform6(const float16 m[6], float16 s[4]) {
  const float16 p = m[1] + m[2], q = m[1] - m[2], r = m[3] + m[4], w = m[3] - m[4];
  s[0] = m[0] + p + r;
  s[1] = q + 2.0f * w;
  s[2] = p + 4.0f * r;
  s[3] = q + 8.0f * w + m[5];
}

// t = G g for the 3 taps g of a column (or of a row) of a kernel.
void kernel_transform6(const float16 g[3], float16 t[6]) {
  const float16 even = g[0] + g[2];
  t[0] = 0.25f * g[0];
  t[1] = (-1.0f / 6.0f) * (even + g[1]);
  t[2] = (-1.0f / 6.0f) * (even - g[1]);
  t[3] = (1.0f / 24.0f) * g[0] + (1.0f / 12.0f) * g[1] + (1.0f / 6.0f) * g[2];
  t[4] = (1.0f / 24.0f) * g[0] - (1.0f / 12.0f) * g[1] + (1.0f / 6.0f) * g[2];
  t[5] = g[2];
}

// Work-item (b, co): U[co][e][16 b .. 16 b + 15], as winograd_weights in conv2d_winograd.cl.
__kernel void winograd4_weights(const int Cout, const int Cin, const int flip, __global const float* w,
                                const int w_off, __global float* u, const int u_off, const int u_row,
                                const int streaming) {
  const int ci0 = get_global_id(0) * 16;
  const int co = get_global_id(1);
  if (ci0 >= Cin || co >= Cout) return;
  const int lanes = min(16, Cin - ci0);
  float taps[9][16];
  load_kernel_taps(taps[0], w + w_off, Cout, Cin, co, ci0, lanes, flip);
  // t = G g down the kernel's columns (6 x 3), then u = t G^T along the rows (6 x 6).
  float16 t[3][6];
  for (int j = 0; j < 3; ++j) {
    const float16 column[3] = {vload16(0, taps[j]), vload16(0, taps[3 + j]), vload16(0, taps[6 + j])};
    kernel_transform6(column, t[j]);
  }
  __global float* out = u + u_off + co * 36 * u_row + ci0;
  for (int i = 0; i < 6; ++i) {
    const float16 row[3] = {t[0][i], t[1][i], t[2][i]};
    float16 transformed[6];
    kernel_transform6(row, transformed);
    for (int j = 0; j < 6; ++j) store_lanes(transformed[j], out + (6 * i + j) * u_row, lanes, streaming);
  }
}

// Work-item (b, c): tiles t = 16 b .. 16 b + 15 of the chunk (numbered as in
// conv2d_winograd.cl's winograd_input), tile (ty, tx) reading input rows 4 ty - pad .. + 5 and
// columns 4 tx - pad .. + 5 of channel c. Lane l of element e goes to
// v + e * e_stride + (t / width) * C * width + c * width + t % width; the launch covers every
// panel lane, those past T written as zero.
__kernel void winograd4_input(const int C, const int H, const int W, const int pad, const int TH, const int TW,
                              const int T, const int width, const int e_stride, __global const float* x,
                              const int x_off, __global float* v_out, const int v_off, const int streaming) {
  const int t0 = get_global_id(0) * 16;
  const int c = get_global_id(1);
  if (c >= C) return;
  float d[36][16];
  load_tile_patches(d[0], 6, pad, t0, T, TH, TW, x + x_off, C, c, H, W);
  // r = B^T d down the columns j, then B^T along the rows i.
  float16 r[6][6];  // r[j][i]
  for (int j = 0; j < 6; ++j) {
    float16 column[6];
    for (int i = 0; i < 6; ++i) column[i] = vload16(0, d[6 * i + j]);
    input_transform6(column, r[j]);
  }
  __global float* out = v_out + v_off + (t0 / width) * C * width + c * width + t0 % width;
  for (int i = 0; i < 6; ++i) {
    const float16 row[6] = {r[0][i], r[1][i], r[2][i], r[3][i], r[4][i], r[5][i]};
    float16 v[6];
    input_transform6(row, v);
    for (int j = 0; j < 6; ++j) store16(v[j], out + (6 * i + j) * e_stride, streaming);
  }
}

// Work-item (b, co): the output pixels of tiles t = 16 b .. 16 b + 15 of channel co, as
// winograd_output in conv2d_winograd.cl (rows of M_e ldm >= T floats apart, a multiple of 16;
// residual may be y itself).
__kernel void winograd4_output(const int Cout, const int OH, const int OW, const int TH, const int TW, const int T,
                               const int ldm, const int e_stride, __global const float* m, const int m_off,
                               __global const float* bias, const int bias_off, __global const float* residual,
                               const int residual_off, const int relu, __global float* y, const int y_off) {
  const int t0 = get_global_id(0) * 16;
  const int co = get_global_id(1);
  if (t0 >= T || co >= Cout) return;
  __global const float* in = m + m_off + co * ldm + t0;
  // s = A^T m down the columns j, then A^T along the rows a: out[4 * a + b] is pixel (a, b).
  float16 s[6][4];  // s[j][a]
  for (int j = 0; j < 6; ++j) {
    float16 column[6];
    for (int i = 0; i < 6; ++i) column[i] = vload16(0, in + (6 * i + j) * e_stride);
    output_transform6(column, s[j]);
  }
  float out[16][16];
  for (int a = 0; a < 4; ++a) {
    const float16 row[6] = {s[0][a], s[1][a], s[2][a], s[3][a], s[4][a], s[5][a]};
    float16 pixels[4];
    output_transform6(row, pixels);
    for (int b = 0; b < 4; ++b) vstore16(pixels[b], 0, out[4 * a + b]);
  }
  const float b = bias ? bias[bias_off + co] : 0.0f;
  const int lanes = min(16, T - t0);
  int3 tile = tile_of(t0, TH, TW);
  for (int l = 0; l < lanes; ++l) {
    const int base = (tile.x * Cout + co) * OH * OW;
    const int ow0 = 4 * tile.z;
    for (int a = 0; a < 4; ++a) {
      const int oh = 4 * tile.y + a;
      if (oh >= OH) break;
      const int p = base + oh * OW + ow0;
      if (ow0 + 3 < OW) {  // the tile's whole row lies inside the output
        float4 value = (float4)(out[4 * a][l], out[4 * a + 1][l], out[4 * a + 2][l], out[4 * a + 3][l]) + b;
        if (residual) value += vload4(0, residual + residual_off + p);
        vstore4(relu ? fmax(value, 0.0f) : value, 0, y + y_off + p);
        continue;
      }
      for (int k = 0; ow0 + k < OW; ++k) {
        float value = out[4 * a + k][l] + b;
        if (residual) value += residual[residual_off + p + k];
        y[y_off + p + k] = relu ? fmax(value, 0.0f) : value;
      }
    }
    tile = next_tile(tile, TH, TW);
  }
}

// The weight gradient, as conv2d_winograd.cl's with 36 elements: dU_e [Cout, Cin] = dM_e
// [Cout, T] x V_e^T over the tiles, dM = A dY A^T for each 4x4 tile of dy, dW = G^T dU G.

// Work-item (t, b): tile t, input channels ci = 16 b .. 16 b + 15 as lanes, element e of the
// tile's transform for channel ci at v + e * e_stride + (ci / width) * T * width + t * width +
// ci % width (as winograd_input_by_channel in conv2d_winograd.cl).
__kernel void winograd4_input_by_channel(const int C, const int H, const int W, const int pad, const int TH,
                                         const int TW, const int T, const int width, const int e_stride,
                                         __global const float* x, const int x_off, __global float* v_out,
                                         const int v_off, const int streaming) {
  const int t = get_global_id(0);
  const int c0 = get_global_id(1) * 16;
  if (t >= T) return;
  float d[36][16];
  load_channel_patches(d[0], 6, pad, t, TH, TW, x + x_off, C, c0, H, W);
  float16 r[6][6];  // r[j][i] = (B^T d)[i][j]
  for (int j = 0; j < 6; ++j) {
    float16 column[6];
    for (int i = 0; i < 6; ++i) column[i] = vload16(0, d[6 * i + j]);
    input_transform6(column, r[j]);
  }
  __global float* out = v_out + v_off + (c0 / width) * T * width + t * width + c0 % width;
  for (int i = 0; i < 6; ++i) {
    const float16 row[6] = {r[0][i], r[1][i], r[2][i], r[3][i], r[4][i], r[5][i]};
    float16 v[6];
    input_transform6(row, v);
    for (int j = 0; j < 6; ++j) store16(v[j], out + (6 * i + j) * e_stride, streaming);
  }
}

// r = A y for the 4 values y of a column (or a row) of a tile of dy; A = (A^T)^T, 6 x 4.
void dy_transform6(const float16 y[4], float16 r[6]) {
  const float16 even = y[0] + y[2], odd = y[1] + y[3], even4 = y[0] + 4.0f * y[2], odd4 = 2.0f * y[1] + 8.0f * y[3];
  r[0] = y[0];
  r[1] = even + odd;
  r[2] = even - odd;
  r[3] = even4 + odd4;
  r[4] = even4 - odd4;
  r[5] = y[3];
}

// Work-item (b, co): dM_e[co][t] for tiles t = 16 b .. 16 b + 15 of channel co, dM = A dY A^T
// with dY the tile's 4x4 block of dy (zero outside the output); rows of dM_e ldm >= T floats
// (a multiple of 16) apart, element e at e * e_stride; lanes past T are written as zero.
__kernel void winograd4_dy(const int Cout, const int OH, const int OW, const int TH, const int TW, const int T,
                           const int ldm, const int e_stride, __global const float* dy, const int dy_off,
                           __global float* m, const int m_off, const int streaming) {
  const int t0 = get_global_id(0) * 16;
  const int co = get_global_id(1);
  if (t0 >= T || co >= Cout) return;
  float g[16][16];  // g[4 * a + b][l]: pixel (a, b) of lane l's tile
  load_output_blocks(g[0], 4, t0, T, TH, TW, dy + dy_off, Cout, co, OH, OW);
  // r = A dY down the columns b (6 x 4), then r A^T along the rows (6 x 6).
  float16 r[4][6];  // r[b][i]
  for (int b = 0; b < 4; ++b) {
    const float16 column[4] = {vload16(0, g[b]), vload16(0, g[4 + b]), vload16(0, g[8 + b]), vload16(0, g[12 + b])};
    dy_transform6(column, r[b]);
  }
  __global float* out = m + m_off + co * ldm + t0;
  for (int i = 0; i < 6; ++i) {
    const float16 row[4] = {r[0][i], r[1][i], r[2][i], r[3][i]};
    float16 transformed[6];
    dy_transform6(row, transformed);
    for (int j = 0; j < 6; ++j) store16(transformed[j], out + (6 * i + j) * e_stride, streaming);
  }
}

// s = G^T u for the 6 values u of a column (or a row) of dU.
void weights_grad_transform6(const float16 u[6], float16 s[3]) {
  const float16 sum12 = u[1] + u[2], sum34 = u[3] + u[4];
  s[0] = 0.25f * u[0] - (1.0f / 6.0f) * sum12 + (1.0f / 24.0f) * sum34;
  s[1] = (1.0f / 6.0f) * (u[2] - u[1]) + (1.0f / 12.0f) * (u[3] - u[4]);
  s[2] = (1.0f / 6.0f) * (sum34 - sum12) + u[5];
}

// Work-item (b, co): dW[co][ci] = G^T dU G for ci = 16 b .. 16 b + 15 as lanes, dU_e [Cout,
// Cin] at du + e * e_stride. The lanes' 9 taps each are 16 * 9 consecutive floats of dW.
__kernel void winograd4_weights_grad(const int Cout, const int Cin, const int e_stride, __global const float* du,
                                     const int du_off, __global float* dw, const int dw_off) {
  const int ci0 = get_global_id(0) * 16;
  const int co = get_global_id(1);
  if (ci0 >= Cin || co >= Cout) return;
  const int lanes = min(16, Cin - ci0);
  __global const float* in = du + du_off + co * Cin + ci0;
  // t = G^T dU down the columns j (3 x 6), then t G along the rows (3 x 3).
  float16 t[6][3];  // t[j][a]
  for (int j = 0; j < 6; ++j) {
    float16 column[6];
    for (int i = 0; i < 6; ++i) column[i] = load_vec(in + (6 * i + j) * e_stride, lanes);
    weights_grad_transform6(column, t[j]);
  }
  float taps[9][16];
  for (int a = 0; a < 3; ++a) {
    const float16 row[6] = {t[0][a], t[1][a], t[2][a], t[3][a], t[4][a], t[5][a]};
    float16 s[3];
    weights_grad_transform6(row, s);
    for (int b = 0; b < 3; ++b) vstore16(s[b], 0, taps[3 * a + b]);
  }
  __global float* out = dw + dw_off + (co * Cin + ci0) * 9;
  for (int l = 0; l < lanes; ++l)
    for (int k = 0; k < 9; ++k) out[l * 9 + k] = taps[k][l];
}

// 3x3 stride-1 convolution by Winograd's minimal filtering F(2x2, 3x3), NCHW, fp32 (Lavin and
// Gray, "Fast Algorithms for Convolutional Neural Networks", 2016). Each 2x2 block of output
// pixels (a tile) comes from the 4x4 input patch d under it:
//   y = A^T [ sum over ci of (G g G^T) .* (B^T d B) ] A,
// with g the 3x3 kernel of (co, ci) and
//   B^T = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1],  G = [1 0 0; .5 .5 .5; .5 -.5 .5; 0 0 1],
//   A^T = [1 1 1 0; 0 1 -1 -1].
// The sum over channels of element e = 4 * i + j of the 4x4 transformed tiles is a GEMM,
// M_e [Cout, T] = U_e [Cout, Cin] x V_e [Cin, T] over the T tiles of a chunk of images: 16
// products of depth Cin in place of one of depth 9 * Cin (2.25x fewer multiply-adds).
//   winograd_weights: W [Cout, Cin, 3, 3] -> U_e [Cout, Cin], or the same for W' (each kernel
//                     turned by 180 degrees, Cin and Cout swapped: a data gradient)
//   winograd_input:   x -> V_e in the GEMM's panel layout (core/ops/gemm.hpp), zero past T
//   winograd_output:  M_e -> y = A^T m A (+ bias, + residual, ReLU), the pixels of each tile
//                     that lie inside the output
// The weight gradient is the same product's: dU_e [Cout, Cin] = dM_e [Cout, T] x V_e^T with
// dM = A dy A^T for each 2x2 tile of dy, then dW = G^T dU G:
//   winograd_input_by_channel: x -> V_e^T [T, Cin] in the GEMM's panel layout
//   winograd_dy:               dy -> dM_e [Cout, T], rows of ldm floats
//   winograd_weights_grad:     dU_e -> dW [Cout, Cin, 3, 3]
// Work-items handle 16 neighbouring tiles (or input channels) as float16 lanes: PoCL does not
// vectorise across work-items. Element e of V, M, dM and dU starts e * e_stride floats after
// element 0; U is stored [Cout][16][u_row], rows of Cin floats padded to u_row. Every value is
// a fixed formula of its inputs and the GEMM sums in a fixed order: no atomics,
// bitwise-reproducible results.

#define VEC 16  // load_vec and store_vec (vector_io.cl) on the float16 lanes
#include "vector_io.cl"
#include "winograd_tiles.h"

// Work-item (b, co): U[co][e][16 b .. 16 b + 15], U stored [Cout][16][u_row] (the products read
// U_e's rows 16 * u_row floats apart; u_row, an odd number of cache lines, keeps a work-item's
// 16 stores out of one cache set). Kernel (co, ci) is W[co][ci], or with `flip` W[ci][co]
// turned by 180 degrees (W then has Cin rows of Cout kernels).
__kernel void winograd_weights(const int Cout, const int Cin, const int flip, __global const float* w,
                               const int w_off, __global float* u, const int u_off, const int u_row,
                               const int streaming) {
  const int ci0 = get_global_id(0) * 16;
  const int co = get_global_id(1);
  if (ci0 >= Cin || co >= Cout) return;
  const int lanes = min(16, Cin - ci0);
  float taps[9][16];
  load_kernel_taps(taps[0], w + w_off, Cout, Cin, co, ci0, lanes, flip);
  // t = G g (4 x 3), then u = t G^T (4 x 4).
  float16 t[4][3];
  for (int j = 0; j < 3; ++j) {
    const float16 g0 = vload16(0, taps[j]), g1 = vload16(0, taps[3 + j]), g2 = vload16(0, taps[6 + j]);
    t[0][j] = g0;
    t[1][j] = 0.5f * (g0 + g1 + g2);
    t[2][j] = 0.5f * (g0 - g1 + g2);
    t[3][j] = g2;
  }
  __global float* out = u + u_off + co * 16 * u_row + ci0;
  for (int i = 0; i < 4; ++i) {
    const float16 row[4] = {t[i][0], 0.5f * (t[i][0] + t[i][1] + t[i][2]), 0.5f * (t[i][0] - t[i][1] + t[i][2]),
                            t[i][2]};
    for (int j = 0; j < 4; ++j) store_lanes(row[j], out + (4 * i + j) * u_row, lanes, streaming);
  }
}

// v[e] = element e of B^T d B, lane by lane: r = B^T d down the rows i, then B^T along the
// columns j.
void transform_patches(float d[16][16], float16 v[16]) {
  float16 r[4][4];
  for (int j = 0; j < 4; ++j) {
    const float16 d0 = vload16(0, d[j]), d1 = vload16(0, d[4 + j]), d2 = vload16(0, d[8 + j]),
                  d3 = vload16(0, d[12 + j]);
    r[0][j] = d0 - d2;
    r[1][j] = d1 + d2;
    r[2][j] = d2 - d1;
    r[3][j] = d1 - d3;
  }
  for (int i = 0; i < 4; ++i) {
    v[4 * i + 0] = r[i][0] - r[i][2];
    v[4 * i + 1] = r[i][1] + r[i][2];
    v[4 * i + 2] = r[i][2] - r[i][1];
    v[4 * i + 3] = r[i][1] - r[i][3];
  }
}

// Work-item (b, c): tiles t = 16 b .. 16 b + 15 of the chunk, t = (n * TH + ty) * TW + tx for
// tile (ty, tx) of image n, which reads input rows 2 ty - pad .. + 3 and columns 2 tx - pad ..
// + 3 of channel c (zero outside the image). Lane l of element e goes to
// v + e * e_stride + (t / width) * C * width + c * width + t % width; 16 lanes never cross a
// panel (width is 16 or 32). The launch covers every panel lane, those past T written as zero.
__kernel void winograd_input(const int C, const int H, const int W, const int pad, const int TH, const int TW,
                             const int T, const int width, const int e_stride, __global const float* x,
                             const int x_off, __global float* v_out, const int v_off, const int streaming) {
  const int t0 = get_global_id(0) * 16;
  const int c = get_global_id(1);
  if (c >= C) return;
  // The patches, lane by lane: d[4 * i + j][l].
  float d[16][16];
  load_tile_patches(d[0], 4, pad, t0, T, TH, TW, x + x_off, C, c, H, W);
  float16 v[16];
  transform_patches(d, v);
  __global float* out = v_out + v_off + (t0 / width) * C * width + c * width + t0 % width;
  for (int e = 0; e < 16; ++e) store16(v[e], out + e * e_stride, streaming);
}

// Work-item (b, co): the output pixels of tiles t = 16 b .. 16 b + 15 (numbered as in
// winograd_input) of channel co. M_e [Cout, T] has rows of ldm >= T rounded up to 16 floats,
// so every lane reads inside its row. A null bias or residual is left out; residual may be y
// itself (each pixel is read before it is written, by the same work-item).
__kernel void winograd_output(const int Cout, const int OH, const int OW, const int TH, const int TW, const int T,
                              const int ldm, const int e_stride, __global const float* m, const int m_off,
                              __global const float* bias, const int bias_off, __global const float* residual,
                              const int residual_off, const int relu, __global float* y, const int y_off) {
  const int t0 = get_global_id(0) * 16;
  const int co = get_global_id(1);
  if (t0 >= T || co >= Cout) return;
  __global const float* in = m + m_off + co * ldm + t0;
  // s = A^T m (down the rows i), then A^T along the columns j: out[2 * a + b] is pixel (a, b).
  float16 s[2][4];
  for (int j = 0; j < 4; ++j) {
    const float16 m0 = vload16(0, in + j * e_stride), m1 = vload16(0, in + (4 + j) * e_stride),
                  m2 = vload16(0, in + (8 + j) * e_stride), m3 = vload16(0, in + (12 + j) * e_stride);
    s[0][j] = m0 + m1 + m2;
    s[1][j] = m1 - m2 - m3;
  }
  float out[4][16];
  for (int a = 0; a < 2; ++a) {
    vstore16(s[a][0] + s[a][1] + s[a][2], 0, out[2 * a]);
    vstore16(s[a][1] - s[a][2] - s[a][3], 0, out[2 * a + 1]);
  }
  const float b = bias ? bias[bias_off + co] : 0.0f;
  const int lanes = min(16, T - t0);
  int3 tile = tile_of(t0, TH, TW);
  for (int l = 0; l < lanes; ++l) {
    const int base = (tile.x * Cout + co) * OH * OW;
    for (int a = 0; a < 2; ++a) {
      const int oh = 2 * tile.y + a;
      for (int k = 0; k < 2; ++k) {
        const int ow = 2 * tile.z + k;
        if (oh >= OH || ow >= OW) continue;
        const int p = base + oh * OW + ow;
        float value = out[2 * a + k][l] + b;
        if (residual) value += residual[residual_off + p];
        y[y_off + p] = relu ? fmax(value, 0.0f) : value;
      }
    }
    tile = next_tile(tile, TH, TW);
  }
}

// Work-item (t, b): tile t (numbered as in winograd_input), input channels ci = 16 b .. 16 b +
// 15 as lanes. Element e of the tile's transform for channel ci goes to
// v + e * e_stride + (ci / width) * T * width + t * width + ci % width: row t of V_e^T, whose
// panels the weight gradient's products read as op(B). The launch covers every panel lane,
// those past C written as zero.
__kernel void winograd_input_by_channel(const int C, const int H, const int W, const int pad, const int TH,
                                        const int TW, const int T, const int width, const int e_stride,
                                        __global const float* x, const int x_off, __global float* v_out,
                                        const int v_off, const int streaming) {
  const int t = get_global_id(0);
  const int c0 = get_global_id(1) * 16;
  if (t >= T) return;
  float d[16][16];
  load_channel_patches(d[0], 4, pad, t, TH, TW, x + x_off, C, c0, H, W);
  float16 v[16];
  transform_patches(d, v);
  __global float* out = v_out + v_off + (c0 / width) * T * width + t * width + c0 % width;
  for (int e = 0; e < 16; ++e) store16(v[e], out + e * e_stride, streaming);
}

// Work-item (b, co): dM_e[co][t] for tiles t = 16 b .. 16 b + 15 of channel co, dM = A dY A^T
// with dY the tile's 2x2 block of dy (zero outside the output) and A = [1 0; 1 1; 1 -1; 0 -1]:
// the adjoint of winograd_output's A^T m A. Rows of dM_e are ldm >= T floats (a multiple of 16)
// apart, element e at e * e_stride; lanes past T are written as zero.
__kernel void winograd_dy(const int Cout, const int OH, const int OW, const int TH, const int TW, const int T,
                          const int ldm, const int e_stride, __global const float* dy, const int dy_off,
                          __global float* m, const int m_off, const int streaming) {
  const int t0 = get_global_id(0) * 16;
  const int co = get_global_id(1);
  if (t0 >= T || co >= Cout) return;
  float g[4][16];  // g[2 * a + b][l]: pixel (a, b) of lane l's tile
  load_output_blocks(g[0], 2, t0, T, TH, TW, dy + dy_off, Cout, co, OH, OW);
  // r = A dY (4 x 2, down the rows), then r A^T (4 x 4).
  float16 r[4][2];
  for (int b = 0; b < 2; ++b) {
    const float16 y0 = vload16(0, g[b]), y1 = vload16(0, g[2 + b]);
    r[0][b] = y0;
    r[1][b] = y0 + y1;
    r[2][b] = y0 - y1;
    r[3][b] = -y1;
  }
  __global float* out = m + m_off + co * ldm + t0;
  for (int i = 0; i < 4; ++i) {
    store16(r[i][0], out + (4 * i + 0) * e_stride, streaming);
    store16(r[i][0] + r[i][1], out + (4 * i + 1) * e_stride, streaming);
    store16(r[i][0] - r[i][1], out + (4 * i + 2) * e_stride, streaming);
    store16(-r[i][1], out + (4 * i + 3) * e_stride, streaming);
  }
}

// Work-item (b, co): dW[co][ci] = G^T dU G for ci = 16 b .. 16 b + 15 as lanes, dU_e [Cout,
// Cin] at du + e * e_stride. The lanes' 9 taps each are 16 * 9 consecutive floats of dW.
__kernel void winograd_weights_grad(const int Cout, const int Cin, const int e_stride, __global const float* du,
                                    const int du_off, __global float* dw, const int dw_off) {
  const int ci0 = get_global_id(0) * 16;
  const int co = get_global_id(1);
  if (ci0 >= Cin || co >= Cout) return;
  const int lanes = min(16, Cin - ci0);
  __global const float* in = du + du_off + co * Cin + ci0;
  float16 u[16];
  for (int e = 0; e < 16; ++e) u[e] = load_vec(in + e * e_stride, lanes);
  // t = G^T dU (3 x 4, down the rows), then t G (3 x 3); G^T = [1 .5 .5 0; 0 .5 -.5 0; 0 .5 .5 1].
  float taps[9][16];
  for (int j = 0; j < 4; ++j) {
    const float16 u0 = u[j], u1 = u[4 + j], u2 = u[8 + j], u3 = u[12 + j];
    u[j] = u0 + 0.5f * (u1 + u2);
    u[4 + j] = 0.5f * (u1 - u2);
    u[8 + j] = 0.5f * (u1 + u2) + u3;
  }
  for (int a = 0; a < 3; ++a) {
    const float16 t0 = u[4 * a], t1 = u[4 * a + 1], t2 = u[4 * a + 2], t3 = u[4 * a + 3];
    vstore16(t0 + 0.5f * (t1 + t2), 0, taps[3 * a]);
    vstore16(0.5f * (t1 - t2), 0, taps[3 * a + 1]);
    vstore16(0.5f * (t1 + t2) + t3, 0, taps[3 * a + 2]);
  }
  __global float* out = dw + dw_off + (co * Cin + ci0) * 9;
  for (int l = 0; l < lanes; ++l)
    for (int k = 0; k < 9; ++k) out[l * 9 + k] = taps[k][l];
}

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
// Work-items handle 16 neighbouring tiles (or input channels) as float16 lanes: PoCL does not
// vectorise across work-items. Element e of U, V and M starts e * e_stride floats after
// element 0. Every value is a fixed formula of its inputs and the GEMM sums in a fixed order:
// no atomics, bitwise-reproducible results.

// Work-item (b, co): U[co][e][16 b .. 16 b + 15], U stored [Cout][16][Cin] (the products read
// U_e's rows 16 * Cin floats apart). Kernel (co, ci) is W[co][ci], or with `flip` W[ci][co]
// turned by 180 degrees (W then has Cin rows of Cout kernels).
__kernel void winograd_weights(const int Cout, const int Cin, const int flip, __global const float* w,
                               const int w_off, __global float* u, const int u_off) {
  const int ci0 = get_global_id(0) * 16;
  const int co = get_global_id(1);
  if (ci0 >= Cin || co >= Cout) return;
  const int lanes = min(16, Cin - ci0);
  float taps[9][16];
  for (int l = 0; l < 16; ++l) {
    __global const float* g = w + w_off + (flip ? (ci0 + l) * Cout + co : co * Cin + ci0 + l) * 9;
    for (int k = 0; k < 9; ++k) taps[k][l] = l < lanes ? g[flip ? 8 - k : k] : 0.0f;
  }
  // t = G g (4 x 3), then u = t G^T (4 x 4).
  float16 t[4][3];
  for (int j = 0; j < 3; ++j) {
    const float16 g0 = vload16(0, taps[j]), g1 = vload16(0, taps[3 + j]), g2 = vload16(0, taps[6 + j]);
    t[0][j] = g0;
    t[1][j] = 0.5f * (g0 + g1 + g2);
    t[2][j] = 0.5f * (g0 - g1 + g2);
    t[3][j] = g2;
  }
  __global float* out = u + u_off + co * 16 * Cin + ci0;
  for (int i = 0; i < 4; ++i) {
    const float16 row[4] = {t[i][0], 0.5f * (t[i][0] + t[i][1] + t[i][2]), 0.5f * (t[i][0] - t[i][1] + t[i][2]),
                            t[i][2]};
    for (int j = 0; j < 4; ++j) {
      __global float* at = out + (4 * i + j) * Cin;
      if (lanes == 16) {
        vstore16(row[j], 0, at);
      } else {
        float s[16];
        vstore16(row[j], 0, s);
        for (int l = 0; l < lanes; ++l) at[l] = s[l];
      }
    }
  }
}

// Work-item (b, c): tiles t = 16 b .. 16 b + 15 of the chunk, t = (n * TH + ty) * TW + tx for
// tile (ty, tx) of image n, which reads input rows 2 ty - pad .. + 3 and columns 2 tx - pad ..
// + 3 of channel c (zero outside the image). Lane l of element e goes to
// v + e * e_stride + (t / width) * C * width + c * width + t % width; 16 lanes never cross a
// panel (width is 16 or 32). The launch covers every panel lane, those past T written as zero.
__kernel void winograd_input(const int C, const int H, const int W, const int pad, const int TH, const int TW,
                             const int T, const int width, const int e_stride, __global const float* x,
                             const int x_off, __global float* v, const int v_off) {
  const int t0 = get_global_id(0) * 16;
  const int c = get_global_id(1);
  if (c >= C) return;
  // The patches, lane by lane: d[4 * i + j][l].
  float d[16][16];
  const int per_image = TH * TW;
  int n = t0 / per_image, ty = t0 % per_image / TW, tx = t0 % TW;
  for (int l = 0; l < 16; ++l) {
    const bool live = t0 + l < T;
    __global const float* plane = x + x_off + (n * C + c) * H * W;
    const int h0 = 2 * ty - pad, w0 = 2 * tx - pad;
    if (live && h0 >= 0 && h0 + 3 < H && w0 >= 0 && w0 + 3 < W) {  // inside the image: no tests
      for (int i = 0; i < 4; ++i) {
        const float4 row = vload4(0, plane + (h0 + i) * W + w0);
        d[4 * i][l] = row.x;
        d[4 * i + 1][l] = row.y;
        d[4 * i + 2][l] = row.z;
        d[4 * i + 3][l] = row.w;
      }
    } else {
      for (int i = 0; i < 4; ++i) {
        const int h = h0 + i;
        const bool row_inside = live && h >= 0 && h < H;
        for (int j = 0; j < 4; ++j) {
          const int w = w0 + j;
          d[4 * i + j][l] = row_inside && w >= 0 && w < W ? plane[h * W + w] : 0.0f;
        }
      }
    }
    if (++tx == TW) {
      tx = 0;
      if (++ty == TH) {
        ty = 0;
        ++n;
      }
    }
  }
  // r = B^T d (down the rows i), then B^T applied along the columns j.
  float16 r[4][4];
  for (int j = 0; j < 4; ++j) {
    const float16 d0 = vload16(0, d[j]), d1 = vload16(0, d[4 + j]), d2 = vload16(0, d[8 + j]),
                  d3 = vload16(0, d[12 + j]);
    r[0][j] = d0 - d2;
    r[1][j] = d1 + d2;
    r[2][j] = d2 - d1;
    r[3][j] = d1 - d3;
  }
  __global float* out = v + v_off + (t0 / width) * C * width + c * width + t0 % width;
  for (int i = 0; i < 4; ++i) {
    vstore16(r[i][0] - r[i][2], 0, out + (4 * i + 0) * e_stride);
    vstore16(r[i][1] + r[i][2], 0, out + (4 * i + 1) * e_stride);
    vstore16(r[i][2] - r[i][1], 0, out + (4 * i + 2) * e_stride);
    vstore16(r[i][1] - r[i][3], 0, out + (4 * i + 3) * e_stride);
  }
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
  const int per_image = TH * TW, lanes = min(16, T - t0);
  int n = t0 / per_image, ty = t0 % per_image / TW, tx = t0 % TW;
  for (int l = 0; l < lanes; ++l) {
    const int base = (n * Cout + co) * OH * OW;
    for (int a = 0; a < 2; ++a) {
      const int oh = 2 * ty + a;
      for (int k = 0; k < 2; ++k) {
        const int ow = 2 * tx + k;
        if (oh >= OH || ow >= OW) continue;
        const int p = base + oh * OW + ow;
        float value = out[2 * a + k][l] + b;
        if (residual) value += residual[residual_off + p];
        y[y_off + p] = relu ? fmax(value, 0.0f) : value;
      }
    }
    if (++tx == TW) {
      tx = 0;
      if (++ty == TH) {
        ty = 0;
        ++n;
      }
    }
  }
}

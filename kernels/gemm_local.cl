// GEMM for GPUs: the product of kernels/gemm.cl (same arguments, same op(B) layouts, same
// epilogue, same split-K partials; see there) computed by work-groups of NDIMC x MDIMC
// work-items, each group an MWG x NWG tile of C. The group stages KWG values of K of its rows
// of op(A) and its columns of op(B) in __local memory, then every work-item multiplies them
// into an MWI x NWI block of accumulators in registers. Work-item (x, y) owns rows
// y + i * MDIMC and columns x + j * NDIMC of the tile, so neighbouring work-items read
// neighbouring __local words and store neighbouring columns of C.
//
// Each accumulator adds its terms in increasing k with one fma each, as gemm_tiled does, so
// both kernels give the same bits for a product (the epilogue's exp may differ in the last
// place). Nonzero masks are not supported here (no A_MASK, and the GEMM_EPILOGUE_OUT_MASK bit
// is ignored): their words describe gemm_tiled's 8-row tiles, and the host runs gemm_tiled for
// every product that reads or writes one.
#include "gemm_options.cl"
#ifndef MWG
#define MWG 64
#endif
#ifndef NWG
#define NWG 64
#endif
#ifndef KWG
#define KWG 16
#endif
#ifndef MDIMC
#define MDIMC 16
#endif
#ifndef NDIMC
#define NDIMC 16
#endif
#define MWI (MWG / MDIMC)
#define NWI (NWG / NDIMC)
#define ITEMS (MDIMC * NDIMC)

__kernel __attribute__((reqd_work_group_size(NDIMC, MDIMC, 1)))
void gemm_local(const int M, const int N, const int K, const int k_chunk, const int splits,
                const float alpha, const float beta,
                __global const float* A, const int a_off, const int lda, const int stride_a,
                __global const float* B, const int b_off, const int ldb, const int b_tile_stride,
                const int stride_b,
                __global float* C, const int c_off, const int ldc, const int stride_c,
                const int c_split_stride, const int epilogue,
                __global const float* bias, const int bias_off,
                __global const float* col_scale, const int scale_off,
                __global float* out2, const int out2_off, const int ld2, const int stride2,
                __global const float* out2_scale, const int out2_scale_off,
                __global const float* out2_shift, const int out2_shift_off) {
  const int x = get_local_id(0), y = get_local_id(1);
  const int item = y * NDIMC + x;
  const int n_base = get_group_id(0) * NWG, m_base = get_group_id(1) * MWG;
  const int batch = get_global_id(2) / splits;
  const int split = get_global_id(2) % splits;
  const int k_begin = split * k_chunk;
  const int k_end = min(K, k_begin + k_chunk);
  __global const float* a = A + a_off + batch * stride_a;
  __global const float* b = B + b_off + batch * stride_b;

  __local float a_tile[KWG][MWG];
  __local float b_tile[KWG][NWG];
  float acc[MWI][NWI];
#pragma unroll
  for (int i = 0; i < MWI; ++i)
#pragma unroll
    for (int j = 0; j < NWI; ++j) acc[i][j] = 0.0f;

  // Every work-item reaches every barrier: the loop bounds are the same for the whole group.
  for (int k0 = k_begin; k0 < k_end; k0 += KWG) {
    const int depth = min(KWG, k_end - k0);
    // Entries past M, N or the chunk's end are staged as zeros and never multiplied in.
    for (int e = item; e < KWG * MWG; e += ITEMS) {
#if TRANS_A
      const int kk = e / MWG, mm = e % MWG;  // consecutive work-items: consecutive m
#else
      const int mm = e / KWG, kk = e % KWG;  // consecutive work-items: consecutive k
#endif
      const int m = m_base + mm, k = k0 + kk;
      float v = 0.0f;
      if (m < M && kk < depth) {
#if TRANS_A
        v = a[k * lda + m];
#else
        v = a[m * lda + k];
#endif
      }
      a_tile[kk][mm] = v;
    }
    for (int e = item; e < KWG * NWG; e += ITEMS) {
      const int kk = e / NWG, nn = e % NWG;
      const int n = n_base + nn, k = k0 + kk;
      b_tile[kk][nn] = n < N && kk < depth ? b[(n / TN) * b_tile_stride + k * ldb + n % TN] : 0.0f;
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    for (int kk = 0; kk < depth; ++kk) {
      float av[MWI], bv[NWI];
#pragma unroll
      for (int i = 0; i < MWI; ++i) av[i] = a_tile[kk][y + i * MDIMC];
#pragma unroll
      for (int j = 0; j < NWI; ++j) bv[j] = b_tile[kk][x + j * NDIMC];
#pragma unroll
      for (int i = 0; i < MWI; ++i)
#pragma unroll
        for (int j = 0; j < NWI; ++j) acc[i][j] = fma(av[i], bv[j], acc[i][j]);
    }
    barrier(CLK_LOCAL_MEM_FENCE);
  }

  __global float* c = C + c_off + batch * stride_c + split * c_split_stride;
  const bool scaled = (epilogue & GEMM_EPILOGUE_SCALE) != 0, biased = (epilogue & GEMM_EPILOGUE_BIAS) != 0;
  const bool row_biased = (epilogue & GEMM_EPILOGUE_ROW_BIAS) != 0;
  const bool relu = (epilogue & GEMM_EPILOGUE_RELU) != 0, sigmoid = (epilogue & GEMM_EPILOGUE_SIGMOID) != 0;
  const bool writes_out2 = (epilogue & GEMM_EPILOGUE_OUT2) != 0;
#pragma unroll
  for (int j = 0; j < NWI; ++j) {
    const int n = n_base + x + j * NDIMC;
    if (n >= N) break;
    // The column's per-column operands; those the epilogue leaves off are not read.
    const float scale_n = scaled ? col_scale[scale_off + n] : 0.0f;
    const float bias_n = biased ? bias[bias_off + n] : 0.0f;
    const float out2_scale_n = writes_out2 ? out2_scale[out2_scale_off + n] : 0.0f;
    const float out2_shift_n = writes_out2 ? out2_shift[out2_shift_off + n] : 0.0f;
#pragma unroll
    for (int i = 0; i < MWI; ++i) {
      const int m = m_base + y + i * MDIMC;
      if (m >= M) break;
      float out = alpha * acc[i][j];
      if (scaled) out *= scale_n;
      if (beta != 0.0f) out = fma(beta, c[m * ldc + n], out);
      if (biased) out += bias_n;
      if (row_biased) out += bias[bias_off + m];
      if (relu) out = fmax(out, 0.0f);
      if (sigmoid) out = 1.0f / (1.0f + exp(-out));
      c[m * ldc + n] = out;
      if (writes_out2)
        out2[out2_off + batch * stride2 + m * ld2 + n] = fmax(fma(out2_scale_n, out, out2_shift_n), 0.0f);
    }
  }
}

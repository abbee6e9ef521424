// GEMM, row-major: C = epilogue(alpha * op(A) * op(B) + beta * C) for `batch` matrices.
// TRANS_A selects op(A); op(B) is read as K rows of whole tiles, either the caller's B (the
// host uses it only when it is not transposed and N is a multiple of TN) or the panels that
// gemm_pack_b writes. The epilogue's parts are the bits of the `epilogue` argument
// (gemm_epilogue.h), in this order: GEMM_EPILOGUE_SCALE multiplies the product by
// col_scale[n] (before beta * C); _BIAS adds bias[n] (_ROW_BIAS bias[m] instead: a conv's
// output channels are the rows); _RELU clamps at zero; _SIGMOID stores
// the logistic of the result. _OUT2 also stores relu(out2_scale[n] * v + out2_shift[n]) of
// the final value v into a second [M, N] matrix: the decoder's next (eval-mode) CBN + ReLU,
// so its activations need no separate pass. The bits are uniform per launch and act after the
// K loop, so one program serves every epilogue; the -D options are what shapes that loop.
//
// Nonzero masks (A_MASK, GEMM_EPILOGUE_OUT_MASK; batch 1, no split K; the layout is
// gemm_mask_layout.h's, shared with the host): bit j of word r * words + w says whether rows
// [TM * r, TM * r + TM) of a matrix hold a nonzero in column 32 * w + j. _OUT_MASK writes
// that mask of the stored result (out2 when _OUT2, else C); A_MASK reads A's mask and skips
// the k where all TM rows of the tile's A are zero: those terms add exactly zero, and the
// ReLU activations the decoder multiplies are 50-80% such zeros (whole dead channels and
// zeros shared by neighbouring rays).
//
// gemm_tiled: one work-item computes a TM x (16 * TNV) tile of C with float16 accumulators
// held in registers, reading A and B straight from global memory (the CPU caches them; on
// PoCL local-memory tiling with barriers only serialises the work-items). Each k step loads
// TNV vectors of B and TM_PASS scalars of A for TM_PASS * TNV vector FMAs. The tile's rows are
// accumulated in passes over K of TM_PASS rows each, so that a pass's accumulators fit the
// vector registers: 8 x 32 in one pass (16 accumulators) where vectors hold 16 floats
// (AVX-512: 32 registers), as fast as any tile tried there (4/6/8/12/16 rows, 1/2/4 vectors;
// see docs/BENCHMARKS.md); passes of 2 rows where they hold 8 (AVX2: 16 registers, which 8
// rows' 32 accumulators would spill out of). A pass re-reads the tile's op(B) rows, from L1.
// Passes change no result: every sum adds the same terms in the same order.
#include "gemm_options.cl"
#ifndef A_MASK
#define A_MASK 0
#endif
#ifndef TM
#define TM 8
#endif
#ifndef TM_PASS
#define TM_PASS TM
#endif
#if TM % TM_PASS != 0
#error "TM_PASS must divide TM"
#endif
#if A_MASK && TRANS_A
#error "A_MASK describes a row-major, not transposed, A"
#endif
// A masked product's K block, in mask words (the decoder's K of 256 in one).
#define MASK_LIST_WORDS 8

#include "gemm_mask_layout.h"
// lane_bits and nonzero_mask build a mask word from two 16-lane halves.
#if GEMM_MASK_WORD_COLUMNS != 32
#error "a mask word must cover 32 columns, one bit each"
#endif
// The work-item that stores a tile writes its mask word: a tile is one word wide (TNV = 2;
// with TNV = 1, for N <= 16, the one tile of a row fills the word's low 16 bits) and as
// tall as a word. Every program can write an output mask (a runtime bit), so every one
// needs such tiles.
#if TM != GEMM_MASK_ROWS || (TNV == 2 && TN != GEMM_MASK_WORD_COLUMNS) || TNV > 2
#error "masks need gemm_tiled's tiles to be GEMM_MASK_ROWS x GEMM_MASK_WORD_COLUMNS"
#endif

// 16 per-column values from column n on; past N (only the last column tile can be partial)
// they are zero.
float16 load_columns(__global const float* v, const int n, const int N) {
  if (n + 16 <= N) return vload16(0, v + n);
  float tmp[16];
  for (int x = 0; x < 16; ++x) tmp[x] = n + x < N ? v[n + x] : 0.0f;
  return vload16(0, tmp);
}

// Bit x set where lane x of v is nonzero (v holds -1 / 0 per lane, as a vector compare gives).
uint lane_bits(const int16 v) {
  const int16 b = v & (int16)(1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192, 16384, 32768);
  const int8 h8 = b.lo | b.hi;
  const int4 h4 = h8.lo | h8.hi;
  const int2 h2 = h4.lo | h4.hi;
  return (uint)(h2.x | h2.y);
}

// Tile rows past M read row M - 1 (valid memory) and are never stored. Columns past N read
// the zero padding of a packed B, or are absent because the host only uses the caller's B
// when N is a multiple of TN. K is split in chunks of k_chunk: with splits > 1, split s of
// batch b writes its raw partial sums to C + b * stride_c + s * c_split_stride (the host
// then passes alpha 1, beta 0 and no epilogue) and gemm_reduce adds them up.
__kernel void gemm_tiled(const int M, const int N, const int K, const int k_chunk, const int splits,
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
                         __global const float* out2_shift, const int out2_shift_off,
                         __global const uint* a_mask, const int a_mask_off,
                         __global uint* out_mask, const int out_mask_off) {
  const int tile_n = get_global_id(0);
  const int m0 = get_global_id(1) * TM;
  const int n0 = tile_n * TN;
  if (n0 >= N || m0 >= M) return;
  const int batch = get_global_id(2) / splits;
  const int split = get_global_id(2) % splits;
  const int k_begin = split * k_chunk;
  const int k_end = min(K, k_begin + k_chunk);

  __global const float* b = B + b_off + batch * stride_b + tile_n * b_tile_stride;
  // One k step: TNV vectors of op(B)'s row k, times TM_PASS scalars of op(A)'s column k,
  // A_AT(i) being row p + i's.
#define GEMM_K_STEP(A_AT, B_ROW)                                        \
  {                                                                     \
    float16 bv[TNV];                                                    \
    _Pragma("unroll") for (int j = 0; j < TNV; ++j) bv[j] = vload16(j, B_ROW); \
    _Pragma("unroll") for (int i = 0; i < TM_PASS; ++i) {               \
      const float16 av = (float16)(A_AT(i));                            \
      _Pragma("unroll") for (int j = 0; j < TNV; ++j) acc[i][j] = fma(av, bv[j], acc[i][j]); \
    }                                                                   \
  }
  // The first row the tile computes: m0, except that with op(A) transposed a last, partial row
  // tile moves up to end at row M - 1, so that its TM rows are consecutive floats of each row
  // of A: one pointer and constant offsets instead of TM pointers, which the compiler kept on
  // the stack (bench kernels' TN weight gradient: 0.94x the time). The rows it recomputes
  // above m0 are not stored.
  int first_row = m0;
#if TRANS_A
  __global const float* a_col = A + a_off + batch * stride_a;
  if (M >= TM) first_row = min(m0, M - TM);
#else
  __global const float* a_batch = A + a_off + batch * stride_a;
#endif
  // With passes, K is taken in blocks of K_BLOCK (one mask word): every pass runs over a
  // block before the next, so the block's op(A) and op(B) rows stay in L1 between passes, and
  // a pass's accumulators go to memory and back once per block. Without (one pass), the
  // whole range is one block. A masked product takes blocks of MASK_LIST_WORDS words and
  // lists each block's set k once for all its passes (below).
#if A_MASK
#define K_BLOCK (GEMM_MASK_WORD_COLUMNS * MASK_LIST_WORDS)
#elif TM_PASS < TM
#define K_BLOCK GEMM_MASK_WORD_COLUMNS
#else
#define K_BLOCK INT_MAX
#endif
  float16 sums[TM][TNV];
#pragma unroll
  for (int i = 0; i < TM; ++i)
#pragma unroll
    for (int j = 0; j < TNV; ++j) sums[i][j] = (float16)0.0f;
  for (int kb = k_begin; kb < k_end;) {
    const int kb_end = k_end - kb > K_BLOCK ? kb + K_BLOCK : k_end;
#if A_MASK
    // The k of the set bits of this row tile's mask in the block's words (there is no split
    // K, so blocks start at whole words), lowest first: the same k order as the dense loop.
    // Each pass's loop over the list then has one exit to mispredict, not one per word.
    int ks[K_BLOCK];
    int n_ks = 0;
    {
      __global const uint* mask = a_mask + a_mask_off + get_global_id(1) * GEMM_MASK_WORDS(K);
      for (int w = kb / GEMM_MASK_WORD_COLUMNS; w < GEMM_MASK_WORDS(kb_end); ++w) {
        uint bits = mask[w];
        while (bits != 0) {
          ks[n_ks++] = GEMM_MASK_WORD_COLUMNS * w + 31 - (int)clz(bits & (0u - bits));  // the lowest set bit
          bits &= bits - 1;
        }
      }
    }
#endif
#pragma unroll 1
    for (int p = 0; p < TM; p += TM_PASS) {
      float16 acc[TM_PASS][TNV];
#pragma unroll
      for (int i = 0; i < TM_PASS; ++i)
#pragma unroll
        for (int j = 0; j < TNV; ++j) acc[i][j] = sums[p + i][j];
#if TRANS_A
      if (M >= TM) {
        __global const float* ak = a_col + first_row + p + kb * lda;
        __global const float* bk = b + kb * ldb;
#define A_AT_CONSECUTIVE(i) ak[i]
        for (int k = kb; k < kb_end; ++k, ak += lda, bk += ldb) GEMM_K_STEP(A_AT_CONSECUTIVE, bk)
#undef A_AT_CONSECUTIVE
      } else {
        // Fewer than TM rows: the rows past M read row M - 1.
#define A_AT_CLAMPED(i) a_col[k * lda + min(p + i, M - 1)]
        for (int k = kb; k < kb_end; ++k) GEMM_K_STEP(A_AT_CLAMPED, b + k * ldb)
#undef A_AT_CLAMPED
      }
#else
      // Tile rows past M read row M - 1 (valid memory) and are never stored.
      __global const float* a_rows[TM_PASS];
#pragma unroll
      for (int i = 0; i < TM_PASS; ++i) a_rows[i] = a_batch + min(m0 + p + i, M - 1) * lda;
#define A_AT_ROWS(i) a_rows[i][k]
#if A_MASK
      for (int t = 0; t < n_ks; ++t) {
        const int k = ks[t];
        GEMM_K_STEP(A_AT_ROWS, b + k * ldb)
      }
#else
      for (int k = kb; k < kb_end; ++k) GEMM_K_STEP(A_AT_ROWS, b + k * ldb)
#endif
#undef A_AT_ROWS
#endif
      // The epilogue reads the sums from memory, so that the K loop's accumulators, indexed
      // by constants only, stay in registers.
#pragma unroll
      for (int i = 0; i < TM_PASS; ++i)
#pragma unroll
        for (int j = 0; j < TNV; ++j) sums[p + i][j] = acc[i][j];
    }
    kb = kb_end;
  }
#undef K_BLOCK
#undef GEMM_K_STEP

  __global float* c = C + c_off + batch * stride_c + split * c_split_stride;
  const bool scaled = (epilogue & GEMM_EPILOGUE_SCALE) != 0, biased = (epilogue & GEMM_EPILOGUE_BIAS) != 0;
  const bool row_biased = (epilogue & GEMM_EPILOGUE_ROW_BIAS) != 0;
  const bool relu = (epilogue & GEMM_EPILOGUE_RELU) != 0, sigmoid = (epilogue & GEMM_EPILOGUE_SIGMOID) != 0;
  const bool writes_out2 = (epilogue & GEMM_EPILOGUE_OUT2) != 0;
  const bool writes_mask = (epilogue & GEMM_EPILOGUE_OUT_MASK) != 0;
  // The tile's columns of the per-column operands; those the epilogue leaves off are not read.
  float16 bias_v[TNV], scale_v[TNV], out2_scale_v[TNV], out2_shift_v[TNV];
#pragma unroll
  for (int j = 0; j < TNV; ++j) {
    const int n = n0 + 16 * j;
    bias_v[j] = biased ? load_columns(bias + bias_off, n, N) : (float16)0.0f;
    scale_v[j] = scaled ? load_columns(col_scale + scale_off, n, N) : (float16)0.0f;
    out2_scale_v[j] = writes_out2 ? load_columns(out2_scale + out2_scale_off, n, N) : (float16)0.0f;
    out2_shift_v[j] = writes_out2 ? load_columns(out2_shift + out2_shift_off, n, N) : (float16)0.0f;
  }
  int16 nonzero[TNV];
#pragma unroll
  for (int j = 0; j < TNV; ++j) nonzero[j] = (int16)0;
  // A loop over the tile's rows, not unrolled: the epilogue's code (every part, the bits being
  // known only at the launch) is compiled once, not TM times; unrolled, PoCL took about three
  // times as long to compile the kernel at its first launch.
#pragma unroll 1
  for (int i = 0; i < TM; ++i) {
    const int m = first_row + i;
    if (m < m0) continue;
    if (m >= M) break;
    __global float* c_row = c + m * ldc;
#pragma unroll
    for (int j = 0; j < TNV; ++j) {
      const int n = n0 + 16 * j;
      const bool full = n + 16 <= N;
      float16 out = alpha * sums[i][j];
      if (scaled) out *= scale_v[j];
      if (beta != 0.0f) {
        if (full) {
          out = fma((float16)beta, vload16(0, c_row + n), out);
        } else {
          for (int x = 0; x < 16 && n + x < N; ++x) ((float*)&out)[x] = fma(beta, c_row[n + x], ((float*)&out)[x]);
        }
      }
      if (biased) out += bias_v[j];
      if (row_biased) out += bias[bias_off + m];
      if (relu) out = fmax(out, (float16)0.0f);
      if (sigmoid) out = 1.0f / (1.0f + exp(-out));
      if (full) {
        vstore16(out, 0, c_row + n);
      } else {
        for (int x = 0; x < 16 && n + x < N; ++x) c_row[n + x] = ((float*)&out)[x];
      }
      float16 stored = out;  // what the output mask describes: out2 when there is one, else C
      if (writes_out2) {
        const float16 v2 = fmax(fma(out2_scale_v[j], out, out2_shift_v[j]), (float16)0.0f);
        __global float* o2_row = out2 + out2_off + batch * stride2 + m * ld2;
        if (full) {
          vstore16(v2, 0, o2_row + n);
        } else {
          for (int x = 0; x < 16 && n + x < N; ++x) o2_row[n + x] = ((const float*)&v2)[x];
        }
        stored = v2;
      }
      if (writes_mask)
        nonzero[j] |= (stored != (float16)0.0f) &
                      ((int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15) < (int16)(N - n));
    }
  }
  if (writes_mask) {
    uint word = 0;
#pragma unroll
    for (int j = 0; j < TNV; ++j) word |= lane_bits(nonzero[j]) << (16 * j);
    out_mask[out_mask_off + get_global_id(1) * GEMM_MASK_WORDS(N) + tile_n] = word;
  }
}

// Copies op(B) of every batch into panels: panel p holds columns [p * TN, (p + 1) * TN) as
// K rows of TN floats, zero past N, so gemm_tiled reads TN contiguous floats per k step.
// Work-item (v, k, batch) writes the 16 columns [16 * v, 16 * v + 16) of row k: one vector
// store (and, for a B that is not transposed and holds all 16, one vector load).
__kernel void gemm_pack_b(const int N, const int K, __global const float* B, const int b_off, const int ldb,
                          const int stride_b, __global float* P, const int panel_stride, const int stride_p) {
  const int n0 = 16 * get_global_id(0);
  const int k = get_global_id(1);
  const int batch = get_global_id(2);
  if (k >= K) return;
  __global const float* b = B + b_off + batch * stride_b;
  float16 v;
#if TRANS_B
  float t[16];
  for (int x = 0; x < 16; ++x) t[x] = n0 + x < N ? b[(n0 + x) * ldb + k] : 0.0f;
  v = vload16(0, t);
#else
  v = load_columns(b + k * ldb, n0, N);
#endif
  vstore16(v, 0, P + batch * stride_p + (n0 / TN) * panel_stride + k * TN + n0 % TN);
}

// Split-K second pass: C = epilogue(alpha * sum over s of P[s] + beta * C) for 16 columns
// per work-item (explicit vectors: PoCL does not vectorise the loop over s), summing the
// partials in order s = 0, 1, ... so results are bitwise reproducible. The epilogue's bits
// here are GEMM_EPILOGUE_BIAS, _ROW_BIAS and _RELU (the host splits K for no other part).
__kernel void gemm_reduce(const int M, const int N, const int splits, const float alpha, const float beta,
                          __global const float* P, const int split_stride, const int stride_p,
                          __global float* C, const int c_off, const int ldc, const int stride_c,
                          const int epilogue, __global const float* bias, const int bias_off) {
  const int n0 = get_global_id(0) * 16;
  const int m = get_global_id(1);
  const int batch = get_global_id(2);
  if (n0 >= N || m >= M) return;
  const bool biased = (epilogue & GEMM_EPILOGUE_BIAS) != 0, relu = (epilogue & GEMM_EPILOGUE_RELU) != 0;
  const bool row_biased = (epilogue & GEMM_EPILOGUE_ROW_BIAS) != 0;
  const float row_bias = row_biased ? bias[bias_off + m] : 0.0f;
  __global const float* p = P + batch * stride_p + m * N;
  __global float* c = C + c_off + batch * stride_c + m * ldc;
  if (n0 + 16 <= N) {
    float16 acc = vload16(0, p + n0);
    for (int s = 1; s < splits; ++s) acc += vload16(0, p + s * split_stride + n0);
    float16 out = alpha * acc;
    if (beta != 0.0f) out = fma((float16)beta, vload16(0, c + n0), out);
    if (biased) out += vload16(0, bias + bias_off + n0);
    if (row_biased) out += row_bias;
    if (relu) out = fmax(out, (float16)0.0f);
    vstore16(out, 0, c + n0);
    return;
  }
  for (int n = n0; n < N; ++n) {
    float acc = p[n];
    for (int s = 1; s < splits; ++s) acc += p[s * split_stride + n];
    float out = alpha * acc;
    if (beta != 0.0f) out = fma(beta, c[n], out);
    if (biased) out += bias[bias_off + n];
    if (row_biased) out += row_bias;
    if (relu) out = fmax(out, 0.0f);
    c[n] = out;
  }
}

// The nonzero mask (see above) of a row-major [rows, cols] matrix: work-item (w, r) writes
// word w of row tile r from its GEMM_MASK_ROWS rows of GEMM_MASK_WORD_COLUMNS columns.
__kernel void nonzero_mask(const int rows, const int cols, __global const float* x, const int x_off,
                           __global uint* mask, const int mask_off) {
  const int w = get_global_id(0), tile = get_global_id(1);
  const int words = GEMM_MASK_WORDS(cols);
  if (w >= words || tile * GEMM_MASK_ROWS >= rows) return;
  const int c0 = GEMM_MASK_WORD_COLUMNS * w;
  const int16 lane = (int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  int16 lo = (int16)0, hi = (int16)0;
  for (int r = tile * GEMM_MASK_ROWS; r < min(rows, (tile + 1) * GEMM_MASK_ROWS); ++r) {
    __global const float* row = x + x_off + r * cols + c0;
    if (c0 + GEMM_MASK_WORD_COLUMNS <= cols) {
      lo |= vload16(0, row) != (float16)0.0f;
      hi |= vload16(1, row) != (float16)0.0f;
    } else {
      for (int c = 0; c < GEMM_MASK_WORD_COLUMNS && c0 + c < cols; ++c)
        if (row[c] != 0.0f) {
          if (c < 16) lo |= lane == (int16)c;
          else hi |= lane == (int16)(c - 16);
        }
    }
  }
  mask[mask_off + tile * words + w] = lane_bits(lo) | (lane_bits(hi) << 16);
}

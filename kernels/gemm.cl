// GEMM, row-major: C = epilogue(alpha * op(A) * op(B) + beta * C) for `batch` matrices.
// TRANS_A / TRANS_B select op; HAS_BIAS adds bias[n]; RELU clamps at zero.
// One work-item per element of C (reference-grade; to be replaced by a tiled kernel).
#ifndef TRANS_A
#define TRANS_A 0
#endif
#ifndef TRANS_B
#define TRANS_B 0
#endif
#ifndef HAS_BIAS
#define HAS_BIAS 0
#endif
#ifndef RELU
#define RELU 0
#endif

__kernel void gemm_simple(const int M, const int N, const int K, const float alpha, const float beta,
                          __global const float* A, const int a_off, const int lda, const int stride_a,
                          __global const float* B, const int b_off, const int ldb, const int stride_b,
                          __global float* C, const int c_off, const int ldc, const int stride_c,
                          __global const float* bias, const int bias_off) {
  const int n = get_global_id(0);
  const int m = get_global_id(1);
  const int batch = get_global_id(2);
  if (n >= N || m >= M) return;
  A += a_off + batch * stride_a;
  B += b_off + batch * stride_b;
  C += c_off + batch * stride_c;
  float acc = 0.0f;
  for (int k = 0; k < K; ++k) {
#if TRANS_A
    const float a = A[k * lda + m];
#else
    const float a = A[m * lda + k];
#endif
#if TRANS_B
    const float b = B[n * ldb + k];
#else
    const float b = B[k * ldb + n];
#endif
    acc = fma(a, b, acc);
  }
  float out = alpha * acc;
  if (beta != 0.0f) out = fma(beta, C[m * ldc + n], out);
#if HAS_BIAS
  out += bias[bias_off + n];
#endif
#if RELU
  out = fmax(out, 0.0f);
#endif
  C[m * ldc + n] = out;
}

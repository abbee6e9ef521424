// The device's fp32 fused multiply-add rate, the physical limit benchmarks report kernels
// against (`rayonet bench kernels`). Each work-item runs CHAINS independent dependency
// chains of float16 FMAs, enough to cover the FMA latency of a CPU's vector units (the host
// tries several counts: too many spill out of the registers), and reads no memory in the
// loop, so the rate is bounded by the FMA units alone. `out` keeps
// the chains live; its values mean nothing. FLOPs = 2 * 16 * CHAINS * iterations per item.
#ifndef CHAINS
#define CHAINS 8
#endif

__kernel void fma_peak(const int iterations, const float a, const float b, __global float* out) {
  const float16 va = (float16)(a), vb = (float16)(b);
  float16 acc[CHAINS];
#pragma unroll
  for (int c = 0; c < CHAINS; ++c) acc[c] = (float16)((float)get_global_id(0) * 1e-7f + (float)c);
  for (int i = 0; i < iterations; ++i) {
#pragma unroll
    for (int c = 0; c < CHAINS; ++c) acc[c] = fma(acc[c], va, vb);
  }
  float16 sum = acc[0];
#pragma unroll
  for (int c = 1; c < CHAINS; ++c) sum += acc[c];
  const float8 s8 = sum.lo + sum.hi;
  const float4 s4 = s8.lo + s8.hi;
  out[get_global_id(0)] = s4.x + s4.y + s4.z + s4.w;
}

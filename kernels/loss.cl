// Loss and metric over ray batches: logits and targets are row-major [rays, samples].
// Reductions are deterministic: each row is summed in order by one work-item, then a single
// work-group of REDUCE_LOCAL items folds the row results in a fixed pattern (strided
// partial sums, then a tree in local memory), so reruns give bitwise-identical results.
#ifndef REDUCE_LOCAL
#define REDUCE_LOCAL 256
#endif

// Binary cross-entropy with logits, in the overflow-free form
// max(x, 0) - x * y + log1p(exp(-|x|)). Each row is summed as 16 interleaved partial sums
// (explicit float16, so exp and log1p vectorise along the row), then the lanes in order and
// the tail past the last whole vector: a fixed order, so results are reproducible.
float16 bce16(const float16 x, const float16 y) { return fmax(x, 0.0f) - x * y + log1p(exp(-fabs(x))); }

__kernel void bce_row_sums(const int rows, const int cols, __global const float* logits, const int l_off,
                           __global const float* targets, const int t_off, __global float* row_sums) {
  const int r = get_global_id(0);
  if (r >= rows) return;
  logits += l_off + r * cols;
  targets += t_off + r * cols;
  const int whole = cols / 16;
  float16 acc16 = (float16)0.0f;
  for (int v = 0; v < whole; ++v) acc16 += bce16(vload16(v, logits), vload16(v, targets));
  float acc = 0.0f;
  for (int lane = 0; lane < 16; ++lane) acc += ((const float*)&acc16)[lane];
  for (int c = whole * 16; c < cols; ++c) {
    const float x = logits[c];
    acc += fmax(x, 0.0f) - x * targets[c] + log1p(exp(-fabs(x)));
  }
  row_sums[r] = acc;
}

// out[out_off] = scale * sum(x[0..n)); run as exactly one group of REDUCE_LOCAL items.
__kernel void sum_scaled(const int n, __global const float* x, const float scale, __global float* out,
                         const int out_off) {
  __local float partial[REDUCE_LOCAL];
  const int lid = get_local_id(0);
  float acc = 0.0f;
  for (int i = lid; i < n; i += REDUCE_LOCAL) acc += x[i];
  partial[lid] = acc;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int s = REDUCE_LOCAL / 2; s > 0; s >>= 1) {
    if (lid < s) partial[lid] += partial[lid + s];
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (lid == 0) out[out_off] = partial[0] * scale;
}

// dlogits = scale * (sigmoid(x) - y), elementwise; scale folds in 1 / rays and the upstream
// gradient. The sigmoid is evaluated on the side where exp cannot overflow.
__kernel void bce_backward(const int n, const float scale, __global const float* logits, const int l_off,
                           __global const float* targets, const int t_off, __global float* dlogits, const int d_off) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const float x = logits[l_off + i];
  const float e = exp(-fabs(x));
  const float sig = x >= 0.0f ? 1.0f / (1.0f + e) : e / (1.0f + e);
  dlogits[d_off + i] = scale * (sig - targets[t_off + i]);
}

// Per row: (|pred & gt|, |pred | gt|) with pred = logit >= threshold, gt = target >= 0.5.
__kernel void iou_row_counts(const int rows, const int cols, const float threshold, __global const float* logits,
                             const int l_off, __global const float* targets, const int t_off,
                             __global int* counts) {
  const int r = get_global_id(0);
  if (r >= rows) return;
  logits += l_off + r * cols;
  targets += t_off + r * cols;
  int inter = 0, uni = 0;
  for (int c = 0; c < cols; ++c) {
    const int pred = logits[c] >= threshold;
    const int gt = targets[c] >= 0.5f;
    inter += pred & gt;
    uni += pred | gt;
  }
  counts[2 * r] = inter;
  counts[2 * r + 1] = uni;
}

// totals = (sum of intersections, sum of unions) over rows, in 64 bits; one group of
// REDUCE_LOCAL items (integer sums are exact, the fixed pattern just mirrors sum_scaled).
__kernel void sum_counts(const int rows, __global const int* counts, __global long* totals) {
  __local long partial[2 * REDUCE_LOCAL];
  const int lid = get_local_id(0);
  long inter = 0, uni = 0;
  for (int r = lid; r < rows; r += REDUCE_LOCAL) {
    inter += counts[2 * r];
    uni += counts[2 * r + 1];
  }
  partial[2 * lid] = inter;
  partial[2 * lid + 1] = uni;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int s = REDUCE_LOCAL / 2; s > 0; s >>= 1) {
    if (lid < s) {
      partial[2 * lid] += partial[2 * (lid + s)];
      partial[2 * lid + 1] += partial[2 * (lid + s) + 1];
    }
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (lid == 0) {
    totals[0] = partial[0];
    totals[1] = partial[1];
  }
}

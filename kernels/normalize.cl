// Row-wise L2 normalisation of a row-major [rows, cols] matrix, as F.normalize(x, dim=1, eps):
// y = x / max(||x||, eps). One work-item per row, summing its columns in order
// (deterministic). Outputs may alias inputs: each column is read before it is written.

// Rows stride by `cols` in both x and y.
__kernel void l2_normalize_forward(const int rows, const int cols, const float eps, __global const float* x,
                                   const int x_off, __global float* y, const int y_off) {
  const int r = get_global_id(0);
  if (r >= rows) return;
  x += x_off + r * cols;
  y += y_off + r * cols;
  float sq = 0.0f;
  for (int c = 0; c < cols; ++c) sq += x[c] * x[c];
  const float inv = 1.0f / fmax(sqrt(sq), eps);
  for (int c = 0; c < cols; ++c) y[c] = x[c] * inv;
}

// With n = ||x||: dx = (dy - x (x . dy) / n^2) / n where n > eps, and dx = dy / eps where
// the norm is clamped (the clamp passes no gradient to n).
__kernel void l2_normalize_backward(const int rows, const int cols, const float eps, __global const float* x,
                                    const int x_off, __global const float* dy, const int dy_off, __global float* dx,
                                    const int dx_off) {
  const int r = get_global_id(0);
  if (r >= rows) return;
  x += x_off + r * cols;
  dy += dy_off + r * cols;
  dx += dx_off + r * cols;
  float sq = 0.0f, dot = 0.0f;
  for (int c = 0; c < cols; ++c) {
    sq += x[c] * x[c];
    dot += x[c] * dy[c];
  }
  const float n = sqrt(sq);
  const float inv = 1.0f / fmax(n, eps);
  const float k = n > eps ? dot * inv * inv : 0.0f;
  for (int c = 0; c < cols; ++c) dx[c] = inv * (dy[c] - k * x[c]);
}

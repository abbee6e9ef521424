// Elementwise ops over flat float arrays: one work-item per element, dimension 0 only, so
// PoCL's work-group vectoriser turns each kernel into a vector loop over contiguous memory.
// Every kernel may run in place (out aliasing an input): each item reads before it writes
// and touches only its own element.

// y = max(x, 0)
__kernel void relu_forward(const int n, __global const float* x, const int x_off, __global float* y,
                           const int y_off) {
  const int i = get_global_id(0);
  if (i < n) y[y_off + i] = fmax(x[x_off + i], 0.0f);
}

// dx = dy where saved > 0, else 0. `saved` may be the forward input or its output: both are
// positive exactly where the ReLU passes its input through.
__kernel void relu_backward(const int n, __global const float* saved, const int s_off, __global const float* dy,
                            const int dy_off, __global float* dx, const int dx_off) {
  const int i = get_global_id(0);
  if (i < n) dx[dx_off + i] = saved[s_off + i] > 0.0f ? dy[dy_off + i] : 0.0f;
}

// out = a + b
__kernel void add(const int n, __global const float* a, const int a_off, __global const float* b, const int b_off,
                  __global float* out, const int out_off) {
  const int i = get_global_id(0);
  if (i < n) out[out_off + i] = a[a_off + i] + b[b_off + i];
}

// y += alpha * x
__kernel void axpy(const int n, const float alpha, __global const float* x, const int x_off, __global float* y,
                   const int y_off) {
  const int i = get_global_id(0);
  if (i < n) y[y_off + i] = fma(alpha, x[x_off + i], y[y_off + i]);
}

// y = alpha * x
__kernel void scale(const int n, const float alpha, __global const float* x, const int x_off, __global float* y,
                    const int y_off) {
  const int i = get_global_id(0);
  if (i < n) y[y_off + i] = alpha * x[x_off + i];
}

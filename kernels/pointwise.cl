// Elementwise ops over flat float arrays: work-item i covers the VEC floats from VEC * i on
// (vector_io.cl; the array's last vector is read and written lane by lane), dimension 0 only.
// Every kernel may run in place (out aliasing an input): each item reads before it writes
// and touches only its own elements.
#include "vector_io.cl"

// y = max(x, 0)
__kernel void relu_forward(const int n, __global const float* x, const int x_off, __global float* y,
                           const int y_off) {
  const int i = get_global_id(0) * VEC;
  if (i < n) store_vec(fmax(load_vec(x + x_off + i, n - i), (floatV)0.0f), y + y_off + i, n - i);
}

// dx = dy where saved > 0, else 0. `saved` may be the forward input or its output: both are
// positive exactly where the ReLU passes its input through.
__kernel void relu_backward(const int n, __global const float* saved, const int s_off, __global const float* dy,
                            const int dy_off, __global float* dx, const int dx_off) {
  const int i = get_global_id(0) * VEC;
  if (i >= n) return;
  const floatV s = load_vec(saved + s_off + i, n - i), g = load_vec(dy + dy_off + i, n - i);
  store_vec(select((floatV)0.0f, g, s > (floatV)0.0f), dx + dx_off + i, n - i);
}

// dx = (a + b) + c where saved > 0, else 0; c may be null (then a + b): a ReLU's backward from
// the gradients its output collects (a residual block's two paths, a feature map's other use),
// in one pass.
__kernel void relu_backward_sum(const int n, __global const float* saved, const int s_off, __global const float* a,
                                const int a_off, __global const float* b, const int b_off, __global const float* c,
                                const int c_off, __global float* dx, const int dx_off) {
  const int i = get_global_id(0) * VEC;
  if (i >= n) return;
  floatV g = load_vec(a + a_off + i, n - i) + load_vec(b + b_off + i, n - i);
  if (c) g += load_vec(c + c_off + i, n - i);
  const floatV s = load_vec(saved + s_off + i, n - i);
  store_vec(select((floatV)0.0f, g, s > (floatV)0.0f), dx + dx_off + i, n - i);
}

// out = a + b
__kernel void add(const int n, __global const float* a, const int a_off, __global const float* b, const int b_off,
                  __global float* out, const int out_off) {
  const int i = get_global_id(0) * VEC;
  if (i < n) store_vec(load_vec(a + a_off + i, n - i) + load_vec(b + b_off + i, n - i), out + out_off + i, n - i);
}

// y += alpha * x
__kernel void axpy(const int n, const float alpha, __global const float* x, const int x_off, __global float* y,
                   const int y_off) {
  const int i = get_global_id(0) * VEC;
  if (i >= n) return;
  const floatV v = fma((floatV)alpha, load_vec(x + x_off + i, n - i), load_vec(y + y_off + i, n - i));
  store_vec(v, y + y_off + i, n - i);
}

// y = alpha * x
__kernel void scale(const int n, const float alpha, __global const float* x, const int x_off, __global float* y,
                    const int y_off) {
  const int i = get_global_id(0) * VEC;
  if (i < n) store_vec(alpha * load_vec(x + x_off + i, n - i), y + y_off + i, n - i);
}

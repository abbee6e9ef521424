// y = a * x + y: the smallest kernel that proves a device compiles and computes.
// Used by `rayonet selftest` and the runtime tests.
__kernel void saxpy(const int n, const float a, __global const float* x, const int x_off,
                    __global float* y, const int y_off) {
  const int i = get_global_id(0);
  if (i < n) y[y_off + i] = fma(a, x[x_off + i], y[y_off + i]);
}

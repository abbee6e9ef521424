// One Adam step over a flat parameter buffer, as torch.optim.Adam (no weight decay, no
// amsgrad) computes it:
//   m = beta1 * m + (1 - beta1) * g
//   v = beta2 * v + (1 - beta2) * g^2
//   p -= step_size * m / (sqrt(v) / bias2_sqrt + eps)
// with step_size = lr / (1 - beta1^t), bias2_sqrt = sqrt(1 - beta2^t) and the 1 - beta
// factors formed in double on the host.
__kernel void adam_step(const int n, const float beta1, const float one_minus_beta1, const float beta2,
                        const float one_minus_beta2, const float eps, const float step_size, const float bias2_sqrt, __global float* p, const int p_off, __global const float* g,
                        const int g_off, __global float* m, const int m_off, __global float* v, const int v_off) {
  const int i = get_global_id(0);
  if (i >= n) return;
  const float grad = g[g_off + i];
  const float mi = beta1 * m[m_off + i] + one_minus_beta1 * grad;
  const float vi = beta2 * v[v_off + i] + one_minus_beta2 * grad * grad;
  m[m_off + i] = mi;
  v[v_off + i] = vi;
  p[p_off + i] -= step_size * mi / (sqrt(vi) / bias2_sqrt + eps);
}

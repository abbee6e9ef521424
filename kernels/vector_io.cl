// Explicit vectors of VEC floats for memory-bound kernels (included, not built on its own).
// PoCL does not vectorise loops across work-items, so these kernels give each work-item
// VEC neighbouring floats; a run of floats that ends inside a vector is read and written
// lane by lane, so nothing past its end is touched.
#ifndef VEC
#define VEC 8  // the host's kVectorFloats (core/ops/vector_items.hpp) for kernels built without -DVEC
#endif
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define floatV CAT(float, VEC)
#define vloadV CAT(vload, VEC)
#define vstoreV CAT(vstore, VEC)

// The VEC floats at p; lanes from `valid` on are zero and p is not read there.
floatV load_vec(__global const float* p, const int valid) {
  if (valid >= VEC) return vloadV(0, p);
  float t[VEC];
  for (int j = 0; j < VEC; ++j) t[j] = j < valid ? p[j] : 0.0f;
  return vloadV(0, t);
}

// Stores the first `valid` lanes of v (all of them when valid >= VEC) at p.
void store_vec(const floatV v, __global float* p, const int valid) {
  if (valid >= VEC) {
    vstoreV(v, 0, p);
    return;
  }
  float t[VEC];
  vstoreV(v, 0, t);
  for (int j = 0; j < valid; ++j) p[j] = t[j];
}

// The lanes of v added in a fixed order.
float lane_sum(const floatV v) {
  float t[VEC];
  vstoreV(v, 0, t);
  float s = 0.0f;
  for (int j = 0; j < VEC; ++j) s += t[j];
  return s;
}

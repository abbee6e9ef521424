// Copies a rows x cols block between strided row-major layouts: dst[r * dst_ld + c] =
// src[r * src_ld + c]. Concatenation writes each part into its column range of the output;
// splitting (the backward) reads the ranges back. Along the channels of NCHW maps a "row" is
// one image and a part's columns are its C_i * H * W contiguous values.
// Work-item (b, r) copies columns [VEC * b, VEC * b + VEC) of row r (vector_io.cl).
#include "vector_io.cl"
__kernel void copy_block(const int rows, const int cols, __global const float* src, const int src_off,
                         const int src_ld, __global float* dst, const int dst_off, const int dst_ld) {
  const int c0 = get_global_id(0) * VEC, r = get_global_id(1);
  if (c0 >= cols || r >= rows) return;
  const int valid = cols - c0;
  store_vec(load_vec(src + src_off + r * src_ld + c0, valid), dst + dst_off + r * dst_ld + c0, valid);
}

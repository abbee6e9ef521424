// Copies blocks of rows x cols floats between strided row-major layouts:
// dst[b * dst_batch + r * dst_ld + c] = src[b * src_batch + r * src_ld + c]. Concatenation
// writes each part into its column range of the output; splitting (the backward) reads the
// ranges back. Along the channels of NCHW maps a "row" is one image and a part's columns are
// its C_i * H * W contiguous values. A convolution's weight gradient lays dy out channel-major
// ([N, C, P] to [C, N * P]): one block per image.
// Work-item (v, r, b) copies columns [VEC * v, VEC * v + VEC) of row r of block b (vector_io.cl).
#include "vector_io.cl"
__kernel void copy_block(const int rows, const int cols, __global const float* src, const int src_off,
                         const int src_ld, const int src_batch, __global float* dst, const int dst_off,
                         const int dst_ld, const int dst_batch) {
  const int c0 = get_global_id(0) * VEC, r = get_global_id(1), b = get_global_id(2);
  if (c0 >= cols || r >= rows) return;
  const int valid = cols - c0;
  store_vec(load_vec(src + src_off + b * src_batch + r * src_ld + c0, valid),
            dst + dst_off + b * dst_batch + r * dst_ld + c0, valid);
}

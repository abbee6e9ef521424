// Copies a rows x cols block between strided row-major layouts: dst[r * dst_ld + c] =
// src[r * src_ld + c]. Concatenation writes each part into its column range of the output;
// splitting (the backward) reads the ranges back. Along the channels of NCHW maps a "row" is
// one image and a part's columns are its C_i * H * W contiguous values.
__kernel void copy_block(const int rows, const int cols, __global const float* src, const int src_off,
                         const int src_ld, __global float* dst, const int dst_off, const int dst_ld) {
  const int c = get_global_id(0), r = get_global_id(1);
  if (c < cols && r < rows) dst[dst_off + r * dst_ld + c] = src[src_off + r * src_ld + c];
}

// Bilinear resize of NCHW maps with align_corners=True (PyTorch's upsample_bilinear2d):
// output index o reads the input at s = o * scale, scale = (in - 1) / (out - 1) (0 when
// out == 1), between i0 = min(floor(s), in - 1) and i1 = min(i0 + 1, in - 1) with weight
// s - i0 on i1.

// Input index and the weight of its upper neighbour for output index o.
inline int src_index(const int o, const float scale, const int in_size, float* w1) {
  const float s = (float)o * scale;
  const int i0 = min((int)s, in_size - 1);
  *w1 = s - (float)i0;
  return i0;
}

// The local map's y += up(a) + up(b) + up(c), separably (a fifth of the gathers of a direct
// bilinear tap per output): upsample_rows resizes each source along x only, then
// upsample_columns_accumulate3 blends two of those rows per output row (contiguous reads) and
// adds the three into y. Each work-item covers VEC neighbouring output columns
// (vector_io.cl): a row's last vector is read and written lane by lane.
#include "vector_io.cl"

// Work-item (column block, iy, plane): row iy of plane `plane` at output width, columns
// [VEC * block, VEC * block + VEC).
__kernel void upsample_rows(const int in_h, const int in_w, const int out_w, const float scale_w,
                            __global const float* x, const int x_off, __global float* t, const int t_off) {
  const int ox0 = get_global_id(0) * VEC, iy = get_global_id(1), plane = get_global_id(2);
  if (ox0 >= out_w || iy >= in_h) return;
  __global const float* row = x + x_off + (plane * in_h + iy) * in_w;
  float v[VEC];
  for (int j = 0; j < VEC; ++j) {
    float wx1;
    const int x0 = src_index(min(ox0 + j, out_w - 1), scale_w, in_w, &wx1), x1 = min(x0 + 1, in_w - 1);
    v[j] = (1.0f - wx1) * row[x0] + wx1 * row[x1];
  }
  store_vec(vloadV(0, v), t + t_off + (plane * in_h + iy) * out_w + ox0, out_w - ox0);
}

// The y pass of one x-resized source (in_h rows of out_w) at output row oy, columns from ox0
// (`valid` of them).
inline floatV blend_rows(__global const float* t, const int in_h, const int out_w, const float scale_h, const int oy,
                         const int ox0, const int valid) {
  float wy1;
  const int y0 = src_index(oy, scale_h, in_h, &wy1), y1 = min(y0 + 1, in_h - 1);
  return (1.0f - wy1) * load_vec(t + y0 * out_w + ox0, valid) + wy1 * load_vec(t + y1 * out_w + ox0, valid);
}

// y += the y pass of up to three x-resized sources; a source with 0 rows is skipped.
// Work-item (column block, oy, plane).
__kernel void upsample_columns_accumulate3(const int out_h, const int out_w,
                                           const int a_h, const float a_sh, __global const float* a, const int a_off,
                                           const int b_h, const float b_sh, __global const float* b, const int b_off,
                                           const int c_h, const float c_sh, __global const float* c, const int c_off,
                                           __global float* y, const int y_off) {
  const int ox0 = get_global_id(0) * VEC, oy = get_global_id(1), plane = get_global_id(2);
  if (ox0 >= out_w || oy >= out_h) return;
  const int valid = out_w - ox0;
  __global float* out = y + y_off + (plane * out_h + oy) * out_w + ox0;
  floatV v = load_vec(out, valid);
  v += blend_rows(a + a_off + plane * a_h * out_w, a_h, out_w, a_sh, oy, ox0, valid);
  if (b_h > 0) v += blend_rows(b + b_off + plane * b_h * out_w, b_h, out_w, b_sh, oy, ox0, valid);
  if (c_h > 0) v += blend_rows(c + c_off + plane * c_h * out_w, c_h, out_w, c_sh, oy, ox0, valid);
  store_vec(v, out, valid);
}

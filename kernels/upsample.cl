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
// adds the three into y.
// Work-item (ox, iy, plane): row iy of plane `plane` at output width.
__kernel void upsample_rows(const int in_h, const int in_w, const int out_w, const float scale_w,
                            __global const float* x, const int x_off, __global float* t, const int t_off) {
  const int ox = get_global_id(0), iy = get_global_id(1), plane = get_global_id(2);
  if (ox >= out_w || iy >= in_h) return;
  float wx1;
  const int x0 = src_index(ox, scale_w, in_w, &wx1), x1 = min(x0 + 1, in_w - 1);
  __global const float* row = x + x_off + (plane * in_h + iy) * in_w;
  t[t_off + (plane * in_h + iy) * out_w + ox] = (1.0f - wx1) * row[x0] + wx1 * row[x1];
}

// The y pass of one x-resized source (in_h rows of out_w) at output pixel (oy, ox).
inline float blend_rows(__global const float* t, const int in_h, const int out_w, const float scale_h, const int oy,
                        const int ox) {
  float wy1;
  const int y0 = src_index(oy, scale_h, in_h, &wy1), y1 = min(y0 + 1, in_h - 1);
  return (1.0f - wy1) * t[y0 * out_w + ox] + wy1 * t[y1 * out_w + ox];
}

// y += the y pass of up to three x-resized sources; a source with 0 rows is skipped.
__kernel void upsample_columns_accumulate3(const int out_h, const int out_w,
                                           const int a_h, const float a_sh, __global const float* a, const int a_off,
                                           const int b_h, const float b_sh, __global const float* b, const int b_off,
                                           const int c_h, const float c_sh, __global const float* c, const int c_off,
                                           __global float* y, const int y_off) {
  const int ox = get_global_id(0), oy = get_global_id(1), plane = get_global_id(2);
  if (ox >= out_w || oy >= out_h) return;
  __global float* out = y + y_off + (plane * out_h + oy) * out_w + ox;
  float v = *out;
  v += blend_rows(a + a_off + plane * a_h * out_w, a_h, out_w, a_sh, oy, ox);
  if (b_h > 0) v += blend_rows(b + b_off + plane * b_h * out_w, b_h, out_w, b_sh, oy, ox);
  if (c_h > 0) v += blend_rows(c + c_off + plane * c_h * out_w, c_h, out_w, c_sh, oy, ox);
  *out = v;
}

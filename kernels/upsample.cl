// Bilinear resize of channels-last (NHWC) maps with align_corners=True (PyTorch's
// upsample_bilinear2d): output index o reads the input at s = o * scale, scale = (in - 1) /
// (out - 1) (0 when out == 1), between i0 = min(floor(s), in - 1) and i1 = min(i0 + 1, in - 1)
// with weight s - i0 on i1; the four taps blend as PyTorch's do,
//   (1 - wy) * ((1 - wx) * x[y0][x0] + wx * x[y0][x1]) + wy * ((1 - wx) * x[y1][x0] + wx * x[y1][x1]).
// Channels last, each tap is a contiguous row of channels: the kernel reads them as vectors
// (vector_io.cl), with no gathers: 16 at a time (one work-item per pixel; 8 at a time, the
// default, took 1.3-1.6x as long at the encoder's 112 x 112 x 256).
#define VEC 16
#include "vector_io.cl"

// Input index and the weight of its upper neighbour for output index o.
inline int src_index(const int o, const float scale, const int in_size, float* w1) {
  const float s = (float)o * scale;
  const int i0 = min((int)s, in_size - 1);
  *w1 = s - (float)i0;
  return i0;
}

// One source map of upsample_accumulate3_nhwc: its size, its align_corners scales and the
// offsets of its four taps for one output pixel.
typedef struct {
  int row0, row1, col0, col1;  // pixel offsets (in pixels) of the taps within the image
  float wy1, wx1;
} Taps;

inline Taps taps(const int oy, const int ox, const int in_h, const int in_w, const float sh, const float sw) {
  Taps t;
  const int y0 = src_index(oy, sh, in_h, &t.wy1), x0 = src_index(ox, sw, in_w, &t.wx1);
  t.row0 = y0 * in_w;
  t.row1 = min(y0 + 1, in_h - 1) * in_w;
  t.col0 = x0;
  t.col1 = min(x0 + 1, in_w - 1);
  return t;
}

// VEC channels from c of a source image (pixels of `channels` floats) at the taps.
inline floatV blend(__global const float* img, const int channels, const Taps t, const int c, const int valid) {
  const floatV p00 = load_vec(img + (t.row0 + t.col0) * channels + c, valid);
  const floatV p01 = load_vec(img + (t.row0 + t.col1) * channels + c, valid);
  const floatV p10 = load_vec(img + (t.row1 + t.col0) * channels + c, valid);
  const floatV p11 = load_vec(img + (t.row1 + t.col1) * channels + c, valid);
  const float wx0 = 1.0f - t.wx1;
  return (1.0f - t.wy1) * (wx0 * p00 + t.wx1 * p01) + t.wy1 * (wx0 * p10 + t.wx1 * p11);
}

// y [N, out_h, out_w, channels] += up(a) + up(b) + up(c), each source [N, *_h, *_w, channels];
// a source with 0 rows is skipped. Work-item (ox, oy, n): every channel of one output pixel,
// VEC at a time, the sources added in the order a, b, c.
__kernel void upsample_accumulate3_nhwc(const int out_h, const int out_w, const int channels,
                                        const int a_h, const int a_w, const float a_sh, const float a_sw,
                                        __global const float* a, const int a_off,
                                        const int b_h, const int b_w, const float b_sh, const float b_sw,
                                        __global const float* b, const int b_off,
                                        const int c_h, const int c_w, const float c_sh, const float c_sw,
                                        __global const float* c, const int c_off,
                                        __global float* y, const int y_off) {
  const int ox = get_global_id(0), oy = get_global_id(1), n = get_global_id(2);
  if (ox >= out_w || oy >= out_h) return;
  const Taps ta = taps(oy, ox, a_h, a_w, a_sh, a_sw);
  const Taps tb = b_h > 0 ? taps(oy, ox, b_h, b_w, b_sh, b_sw) : ta;
  const Taps tc = c_h > 0 ? taps(oy, ox, c_h, c_w, c_sh, c_sw) : ta;
  __global const float* a_img = a + a_off + n * a_h * a_w * channels;
  __global const float* b_img = b + b_off + n * b_h * b_w * channels;
  __global const float* c_img = c + c_off + n * c_h * c_w * channels;
  __global float* out = y + y_off + ((n * out_h + oy) * out_w + ox) * channels;
  for (int ch = 0; ch < channels; ch += VEC) {
    const int valid = channels - ch;
    floatV v = load_vec(out + ch, valid);
    v += blend(a_img, channels, ta, ch, valid);
    if (b_h > 0) v += blend(b_img, channels, tb, ch, valid);
    if (c_h > 0) v += blend(c_img, channels, tc, ch, valid);
    store_vec(v, out + ch, valid);
  }
}

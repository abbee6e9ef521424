// A chunk's Winograd tiles and their input patches, shared by conv2d_winograd.cl and
// conv2d_winograd4.cl (included, not built on its own): tile t = (n * TH + ty) * TW + tx is tile
// (ty, tx) of image n, TH x TW tiles per image.

// Tile t of a chunk of TH x TW tiles per image: image n, tile row ty, tile column tx.
int3 tile_of(const int t, const int TH, const int TW) {
  const int per_image = TH * TW;
  return (int3)(t / per_image, t % per_image / TW, t % TW);
}

// The next tile after (n, ty, tx).
int3 next_tile(int3 tile, const int TH, const int TW) {
  if (++tile.z == TW) {
    tile.z = 0;
    if (++tile.y == TH) {
      tile.y = 0;
      ++tile.x;
    }
  }
  return tile;
}

// Lane l of the size x size patch of `plane` (H x W) at rows h0 .., columns w0 ..: element (i,
// j) goes to d[(size * i + j) * 16 + l] (d holds size * size rows of 16 lanes); zero outside
// the image, and everywhere unless `live`.
void load_patch(float* d, const int size, const int l, const bool live, __global const float* plane, const int H,
                const int W, const int h0, const int w0) {
  if (live && h0 >= 0 && h0 + size <= H && w0 >= 0 && w0 + size <= W) {  // inside the image: no tests
    for (int i = 0; i < size; ++i)
      for (int j = 0; j < size; ++j) d[(size * i + j) * 16 + l] = plane[(h0 + i) * W + w0 + j];
    return;
  }
  for (int i = 0; i < size; ++i) {
    const int h = h0 + i;
    const bool row_inside = live && h >= 0 && h < H;
    for (int j = 0; j < size; ++j) {
      const int w = w0 + j;
      d[(size * i + j) * 16 + l] = row_inside && w >= 0 && w < W ? plane[h * W + w] : 0.0f;
    }
  }
}

// The size x size input patches (tiles `size - 2` pixels apart, from -pad) of x (images of
// C planes of H x W) into d as load_patch writes them: of tiles t0 .. t0 + 15 of plane c, lane
// by tile (zero from tile T on), or of tile t of planes c0 .. c0 + 15, lane by plane (zero from
// plane C on) with load_channel_patches.
void load_tile_patches(float* d, const int size, const int pad, const int t0, const int T, const int TH,
                       const int TW, __global const float* x, const int C, const int c, const int H, const int W) {
  const int step = size - 2;
  int3 tile = tile_of(t0, TH, TW);
  for (int l = 0; l < 16; ++l) {
    load_patch(d, size, l, t0 + l < T, x + (tile.x * C + c) * H * W, H, W, step * tile.y - pad, step * tile.z - pad);
    tile = next_tile(tile, TH, TW);
  }
}

void load_channel_patches(float* d, const int size, const int pad, const int t, const int TH, const int TW,
                          __global const float* x, const int C, const int c0, const int H, const int W) {
  const int step = size - 2;
  const int3 tile = tile_of(t, TH, TW);
  for (int l = 0; l < 16; ++l)
    load_patch(d, size, l, c0 + l < C, x + (tile.x * C + c0 + l) * H * W, H, W, step * tile.y - pad,
               step * tile.z - pad);
}

// The 9 taps of kernels (co, ci0 + l) into taps[k * 16 + l], lane l from `lanes` on zero:
// W[co][ci] of W [Cout, Cin, 3, 3], or with `flip` W[ci][co] turned by 180 degrees (W then has
// Cin rows of Cout kernels).
void load_kernel_taps(float* taps, __global const float* w, const int Cout, const int Cin, const int co,
                      const int ci0, const int lanes, const int flip) {
  for (int l = 0; l < 16; ++l) {
    __global const float* g = w + (flip ? (ci0 + l) * Cout + co : co * Cin + ci0 + l) * 9;
    for (int k = 0; k < 9; ++k) taps[k * 16 + l] = l < lanes ? g[flip ? 8 - k : k] : 0.0f;
  }
}

// The size x size output blocks of tiles t0 .. t0 + 15 of channel c (of C) of `map` (images of
// OH x OW): pixel (a, b) of lane l's tile goes to g[(size * a + b) * 16 + l]; zero outside the
// output and for tiles from T on.
void load_output_blocks(float* g, const int size, const int t0, const int T, const int TH, const int TW,
                        __global const float* map, const int C, const int c, const int OH, const int OW) {
  int3 tile = tile_of(t0, TH, TW);
  for (int l = 0; l < 16; ++l) {
    const bool live = t0 + l < T;
    __global const float* plane = map + (tile.x * C + c) * OH * OW;
    for (int a = 0; a < size; ++a)
      for (int b = 0; b < size; ++b) {
        const int oh = size * tile.y + a, ow = size * tile.z + b;
        g[(size * a + b) * 16 + l] = live && oh < OH && ow < OW ? plane[oh * OW + ow] : 0.0f;
      }
    tile = next_tile(tile, TH, TW);
  }
}

// Stores the 16 floats of v at p; with `streaming`, past the caches (a non-temporal store, which
// does not first read the line it overwrites) where p is 64-byte aligned. The host asks for it
// for arrays too large to stay in the caches until their reader runs.
void store16(const float16 v, __global float* p, const int streaming) {
  if (streaming && ((ulong)p & 63) == 0)
    __builtin_nontemporal_store(v, (__global float16*)p);
  else
    vstore16(v, 0, p);
}

// The first `lanes` floats of v at p (all 16 by store16 when lanes is 16).
void store_lanes(const float16 v, __global float* p, const int lanes, const int streaming) {
  if (lanes >= 16)
    store16(v, p, streaming);
  else
    store_vec(v, p, lanes);
}

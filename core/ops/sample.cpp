#include "core/ops/sample.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/ops/int_cast.hpp"

namespace rayonet {

namespace {

// Mirrors source_position in kernels/sample.cl operation by operation (one rounding per
// statement, no fma: C++17 without GNU extensions does not contract across statements, and
// the kernel disables contraction), so host and device agree bitwise.
float source_position(float u, std::int64_t size) {
  const float g = 2.0f * u - 1.0f;
  const float shifted = g + 1.0f;
  const float half = shifted * 0.5f;
  const float x = half * static_cast<float>(size - 1);
  return std::fmin(std::fmax(x, 0.0f), static_cast<float>(size - 1));
}

struct Tap {
  std::int64_t pixel;  // y * W + x within the image
  float weight;
};

// The in-bounds taps of one ray, in the kernel's order and with its weights.
int ray_taps(float u, float v, std::int64_t height, std::int64_t width, Tap taps[4]) {
  const float x = source_position(u, width), y = source_position(v, height);
  const std::int64_t x0 = static_cast<std::int64_t>(x), y0 = static_cast<std::int64_t>(y);
  const float wx1 = x - static_cast<float>(x0), wy1 = y - static_cast<float>(y0);
  const float wx0 = 1.0f - wx1, wy0 = 1.0f - wy1;
  const bool has_x1 = x0 + 1 < width, has_y1 = y0 + 1 < height;
  int n = 0;
  taps[n++] = {y0 * width + x0, wy0 * wx0};
  if (has_x1) taps[n++] = {y0 * width + x0 + 1, wy0 * wx1};
  if (has_y1) taps[n++] = {(y0 + 1) * width + x0, wy1 * wx0};
  if (has_x1 && has_y1) taps[n++] = {(y0 + 1) * width + x0 + 1, wy1 * wx1};
  return n;
}

std::string dims(std::int64_t b, std::int64_t t, std::int64_t h, std::int64_t w) {
  return "B=" + std::to_string(b) + ", T=" + std::to_string(t) + ", H=" + std::to_string(h) +
         ", W=" + std::to_string(w);
}

}  // namespace

GridSampleIndex grid_sample_index(Context& ctx, const std::vector<float>& coords, std::int64_t batch, std::int64_t rays,
                                  std::int64_t height, std::int64_t width) {
  if (batch <= 0 || rays <= 0 || height <= 0 || width <= 0)
    throw Error("grid_sample_index: empty problem (" + dims(batch, rays, height, width) + ")");
  if (static_cast<std::int64_t>(coords.size()) != batch * rays * 2)
    throw Error("grid_sample_index: " + std::to_string(coords.size()) + " coordinates for " +
                dims(batch, rays, height, width) + ", expected B * T * 2");
  // Four entries per ray and one start per pixel must be addressable by the kernel's ints.
  if (batch * rays * 4 > INT32_MAX || batch * height * width >= INT32_MAX)
    throw Error("grid_sample_index: too large for 32-bit indexing (" + dims(batch, rays, height, width) + ")");
  for (const float c : coords)
    if (!std::isfinite(c)) throw Error("grid_sample_index: coordinates must be finite");

  // Counting sort of the taps by pixel; rays are visited in increasing order, so every
  // pixel's list is in increasing row order.
  const std::int64_t pixels = height * width;
  std::vector<int> start(static_cast<std::size_t>(batch * pixels + 1), 0);
  Tap taps[4];
  for (std::int64_t r = 0; r < batch * rays; ++r) {
    const int n = ray_taps(coords[2 * r], coords[2 * r + 1], height, width, taps);
    for (int k = 0; k < n; ++k) ++start[static_cast<std::size_t>((r / rays) * pixels + taps[k].pixel + 1)];
  }
  for (std::size_t q = 1; q < start.size(); ++q) start[q] += start[q - 1];
  std::vector<int> next(start.begin(), start.end() - 1);
  std::vector<int> row(static_cast<std::size_t>(start.back()));
  std::vector<float> weight(row.size());
  for (std::int64_t r = 0; r < batch * rays; ++r) {
    const int n = ray_taps(coords[2 * r], coords[2 * r + 1], height, width, taps);
    for (int k = 0; k < n; ++k) {
      const int e = next[static_cast<std::size_t>((r / rays) * pixels + taps[k].pixel)]++;
      row[static_cast<std::size_t>(e)] = static_cast<int>(r);
      weight[static_cast<std::size_t>(e)] = taps[k].weight;
    }
  }
  return {batch, rays, height, width, ctx.upload(start), ctx.upload(row), ctx.upload(weight)};
}

namespace {

struct SampleSizes {
  std::int64_t b, ch, h, w, t;
};

SampleSizes check_forward(const char* op, const Tensor& features, const Tensor& coords, const Tensor& out) {
  if (features.rank() != 4 || features.empty())
    throw Error(std::string(op) + ": features must be a non-empty [B, Ch, H, W] map, got " +
                shape_string(features.shape()));
  const std::int64_t b = features.dim(0), ch = features.dim(1), h = features.dim(2), w = features.dim(3);
  if (coords.rank() != 3 || coords.dim(0) != b || coords.dim(2) != 2 || coords.empty())
    throw Error(std::string(op) + ": coords must be [B=" + std::to_string(b) + ", T > 0, 2], got " +
                shape_string(coords.shape()));
  const std::int64_t t = coords.dim(1);
  if (out.shape() != Shape{b * t, ch})
    throw Error(std::string(op) + ": out must be [B * T, Ch] = " + shape_string({b * t, ch}) + ", got " +
                shape_string(out.shape()));
  return {b, ch, h, w, t};
}


// Work-items per group along the channels, from the device profile.
std::size_t sample_local(const Context& ctx) { return static_cast<std::size_t>(ctx.profile().sample_local); }

}  // namespace

void grid_sample_forward(Context& ctx, const Tensor& features, const Tensor& coords, Tensor& out) {
  const SampleSizes s = check_forward("grid_sample_forward", features, coords, out);
  const auto i = to_int;
  ctx.launch(ctx.kernel("sample.cl", "grid_sample_rays_forward"),
             {static_cast<std::size_t>(s.ch), static_cast<std::size_t>(s.b * s.t)}, {sample_local(ctx), 1}, i(s.ch),
             i(s.h), i(s.w), i(s.t), i(s.b * s.t), features.buffer(), features.offset(), coords.buffer(), coords.offset(),
             out.buffer(), out.offset());
}

void grid_sample_normalized_forward(Context& ctx, const Tensor& features, const Tensor& coords, Tensor& out,
                                    float eps) {
  const SampleSizes s = check_forward("grid_sample_normalized_forward", features, coords, out);
  const auto i = to_int;
  ctx.launch(ctx.kernel("sample.cl", "grid_sample_rays_normalized"), {static_cast<std::size_t>(s.b * s.t)},
             {static_cast<std::size_t>(ctx.profile().sample_rays_local)},
             i(s.ch), i(s.h), i(s.w), i(s.t), i(s.b * s.t), eps, features.buffer(), features.offset(), coords.buffer(),
             coords.offset(), out.buffer(), out.offset());
}

void grid_sample_backward(Context& ctx, const GridSampleIndex& index, const Tensor& dout, Tensor& dfeatures) {
  if (index.batch <= 0 || index.pixel_start.empty())
    throw Error("grid_sample_backward: index was not built (use grid_sample_index)");
  if (dout.rank() != 2 || dout.dim(0) != index.batch * index.rays || dout.empty())
    throw Error("grid_sample_backward: dout must be [B * T = " + std::to_string(index.batch * index.rays) +
                ", Ch > 0], got " + shape_string(dout.shape()));
  const std::int64_t ch = dout.dim(1);
  if (dfeatures.shape() != Shape{index.batch, ch, index.height, index.width})
    throw Error("grid_sample_backward: dfeatures must be " +
                shape_string({index.batch, ch, index.height, index.width}) + " for the index and dout, got " +
                shape_string(dfeatures.shape()));
  const std::int64_t pixels = index.height * index.width;
  ctx.launch(ctx.kernel("sample.cl", "grid_sample_rays_backward"),
             {static_cast<std::size_t>(ch), static_cast<std::size_t>(pixels), static_cast<std::size_t>(index.batch)},
             {sample_local(ctx), 1, 1}, static_cast<int>(ch), static_cast<int>(pixels), index.pixel_start,
             index.entry_row,
             index.entry_weight, dout.buffer(), dout.offset(), dfeatures.buffer(), dfeatures.offset());
}

}  // namespace rayonet

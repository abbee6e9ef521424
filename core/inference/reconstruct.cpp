#include "core/inference/reconstruct.hpp"

#include <chrono>

#include "core/geometry/camera.hpp"
#include "core/geometry/marching_cubes.hpp"
#include "core/model/decoder_inference.hpp"

namespace rayonet {

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

std::vector<float> query_frustum(Context& ctx, InferenceNetwork& net, const std::vector<float>& image,
                                 const ReconstructOptions& options,
                                 const std::function<void(std::int64_t, std::int64_t)>& progress,
                                 double* encoder_ms, DecoderInference::SkipCounts* skip_counts) {
  const ModelConfig& c = net.net.config();
  const std::int64_t size = c.image_size, half = size / 2;
  if (static_cast<std::int64_t>(image.size()) != 3 * size * size)
    throw Error("reconstruct: the image has " + std::to_string(image.size()) + " values, the model takes 3 x " +
                std::to_string(size) + " x " + std::to_string(size));
  if (options.resolution < 2 || options.grid_size < 2 || options.ray_batch < 1)
    throw Error("reconstruct: resolution and grid size must be at least 2, the ray batch at least 1");
  if (!(options.threshold > 0 && options.threshold < 1)) throw Error("reconstruct: threshold must lie in (0, 1)");
  const auto t0 = std::chrono::steady_clock::now();

  // The encoder runs once; every ray batch reuses z and the local map.
  Tensor img = Tensor::from_host(ctx, {1, 3, size, size}, image);
  Tensor z = Tensor::empty(ctx, {1, c.global_dim});
  Tensor local = Tensor::empty(ctx, {1, half, half, c.local_dim});  // channels last
  net.encoder.run(img, z, local);
  ctx.finish();
  if (encoder_ms) *encoder_ms = ms_since(t0);
  const float s = options.scale > 0 ? options.scale : c.default_scale;
  DecoderInference& decoder = net.decoder;
  decoder.set_skip_zeros(options.skip_zero_activations);
  decoder.count_skips(skip_counts);
  decoder.set_condition(z, s);

  const std::int64_t S = options.resolution, rays = S * S, M = c.samples;
  std::vector<float> probabilities(static_cast<std::size_t>(rays * M));
  for (std::int64_t begin = 0; begin < rays; begin += options.ray_batch) {
    const std::int64_t n = std::min<std::int64_t>(options.ray_batch, rays - begin);
    std::vector<float> uv(static_cast<std::size_t>(2 * n));
    for (std::int64_t r = 0; r < n; ++r) {
      const std::int64_t ray = begin + r;
      uv[static_cast<std::size_t>(2 * r)] = static_cast<float>(ray % S) / static_cast<float>(S - 1);
      uv[static_cast<std::size_t>(2 * r + 1)] = static_cast<float>(ray / S) / static_cast<float>(S - 1);
    }
    const Tensor points = Tensor::from_host(ctx, {n, 2}, uv);
    Tensor out = Tensor::empty(ctx, {n, M});
    decoder.run_at_points(points, local, out, DecoderInference::Output::Probabilities);
    ctx.read(out.buffer(), probabilities.data() + begin * M);
    if (progress) progress(begin + n, rays);
  }
  return probabilities;
}

Reconstruction reconstruct(Context& ctx, InferenceNetwork& net, const std::vector<float>& image,
                           const ReconstructOptions& options,
                           const std::function<void(std::int64_t, std::int64_t)>& progress) {
  const ModelConfig& c = net.net.config();
  const auto t0 = std::chrono::steady_clock::now();
  Reconstruction out;
  out.probabilities = query_frustum(ctx, net, image, options, progress, &out.encoder_ms);
  out.network_ms = ms_since(t0);
  out.decoder_ms = out.network_ms - out.encoder_ms;
  const std::int64_t S = options.resolution, M = c.samples;

  // SPEC 3: the frustum resampled to a regular grid, marching cubes, vertices to the camera frame.
  const auto t1 = std::chrono::steady_clock::now();
  FrustumDepths depths;
  depths.d_min = c.depth_min;
  depths.d_max = c.depth_max;
  const ScalarGrid grid = frustum_to_grid(out.probabilities, static_cast<int>(S), static_cast<int>(M),
                                          options.grid_size, options.grid_size, depths);
  out.resample_ms = ms_since(t1);
  const auto t2 = std::chrono::steady_clock::now();
  MarchingCubesOptions mc;
  mc.iso = options.threshold;
  out.mesh = marching_cubes(grid, mc);
  map_vertices(out.mesh, {options.grid_size, options.grid_size, static_cast<int>(M), depths,
                          static_cast<float>(2.0 * Camera::kFocalPixels / Camera::kImageSize)});
  out.marching_ms = ms_since(t2);
  out.meshing_ms = ms_since(t1);
  return out;
}

}  // namespace rayonet

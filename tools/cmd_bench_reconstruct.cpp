// rayonet bench reconstruct --model M --image I [--sizes 32,64,128,256] [--repeats 3]:
// image-to-mesh time split into encoder, decoder, frustum resampling, marching cubes and mesh
// writing for several ray grids S, the growth exponent of each with S, peak memory, and an
// ONet-style point-query decoder at 128^3 on the same device for the paper's speed-up claim.
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "bench/harness.hpp"
#include "core/geometry/mesh_io.hpp"
#include "core/inference/reconstruct.hpp"
#include "core/io/image.hpp"
#include "core/model/checkpoint.hpp"
#include "core/model/decoder.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

namespace {

using bench::median;

struct ReconstructBenchArgs {
  std::string model, image;
  std::vector<int> sizes = {32, 64, 128, 256};
  int repeats = 3, grid = 256;
  bool onet = true;
};

// Least-squares slope of log(t) against log(S): t grows like S^slope.
double growth_exponent(const std::vector<int>& sizes, const std::vector<double>& times) {
  double mx = 0, my = 0;
  const double n = static_cast<double>(sizes.size());
  for (std::size_t i = 0; i < sizes.size(); ++i) mx += std::log(sizes[i]) / n, my += std::log(times[i]) / n;
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    const double dx = std::log(sizes[i]) - mx;
    sxy += dx * (std::log(times[i]) - my);
    sxx += dx * dx;
  }
  return sxx > 0 ? sxy / sxx : 0;
}

// One logit per query through the same decoder blocks (ONet's decoder: 5 CBN ResNet blocks of
// width 256 conditioned on z): `queries` points in batches of `batch`, eval mode. Returns ms.
double onet_style_ms(Context& ctx, const ModelConfig& base, std::int64_t queries, std::int64_t batch) {
  ModelConfig c = base;
  c.samples = 1;  // one occupancy per query instead of 128 per ray
  ModelWeights w(ctx, c);
  w.initialize(ctx, 1);
  const std::vector<float> pts(static_cast<std::size_t>(2 * batch), 0.5f);
  DecoderInputs in{Tensor::from_host(ctx, {batch, 2}, pts), Tensor::zeros(ctx, {batch, c.local_dim}),
                   Tensor::zeros(ctx, {1, c.global_dim}), Tensor::from_host(ctx, {1}, {1.5f})};
  Tensor logits = Tensor::empty(ctx, {batch, 1});
  DecoderCache cache;
  decoder_forward(ctx, w, in, BatchNormMode::Eval, logits, cache);  // warm-up (kernel builds)
  ctx.finish();
  const auto t0 = std::chrono::steady_clock::now();
  for (std::int64_t done = 0; done < queries; done += batch) {
    decoder_forward(ctx, w, in, BatchNormMode::Eval, logits, cache);
    (void)logits.to_host(ctx);  // the host reads each batch, as reconstruct does
  }
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void run(const GlobalOptions& global, const ReconstructBenchArgs& a) {
  Context ctx(global.device);
  RayONet net(ctx, checkpoint_config(a.model), Gradients::None);
  load_checkpoint(ctx, a.model, net.weights());
  InferenceNetwork inference(ctx, net);
  const std::vector<float> image = to_planar_rgb(read_image(a.image, net.config().image_size));
  const std::string mesh_path =
      (std::filesystem::temp_directory_path() / ("rayonet-bench-" + std::to_string(::getpid()) + ".obj")).string();
  ctx.allocator().reset_peak();

  std::printf("device: %s; model %s; image %s; grid %d; medians of %d runs after one warm-up\n",
              ctx.device().name.c_str(), a.model.c_str(), a.image.c_str(), a.grid, a.repeats);
  std::printf("%6s %10s %10s %10s %10s %10s %10s %9s\n", "S", "encoder", "decoder", "resample", "marching", "write",
              "total ms", "faces");
  std::vector<double> totals, decoders;
  for (int S : a.sizes) {
    ReconstructOptions o;
    o.resolution = S;
    o.grid_size = a.grid;
    std::vector<double> enc, dec, res, mc, wr, tot;
    std::size_t faces = 0;
    for (int r = 0; r <= a.repeats; ++r) {
      const Reconstruction out = reconstruct(ctx, inference, image, o);
      const auto t0 = std::chrono::steady_clock::now();
      write_mesh(mesh_path, out.mesh);
      const double write_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (r == 0) continue;
      enc.push_back(out.encoder_ms), dec.push_back(out.decoder_ms), res.push_back(out.resample_ms);
      mc.push_back(out.marching_ms), wr.push_back(write_ms);
      tot.push_back(out.network_ms + out.meshing_ms + write_ms);
      faces = out.mesh.faces.size();
    }
    totals.push_back(median(tot));
    decoders.push_back(median(dec));
    std::printf("%6d %10.1f %10.1f %10.1f %10.1f %10.1f %10.1f %9zu\n", S, median(enc), median(dec), median(res),
                median(mc), median(wr), totals.back(), faces);
  }
  std::filesystem::remove(mesh_path);
  if (a.sizes.size() >= 2)
    std::printf("growth with S (least squares on log-log): total S^%.2f, decoder S^%.2f\n",
                growth_exponent(a.sizes, totals), growth_exponent(a.sizes, decoders));
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("peak device memory in use %.0f MB; peak resident host memory %.0f MB\n",
              static_cast<double>(ctx.allocator().stats().peak_bytes_in_use) / 1e6,
              static_cast<double>(usage.ru_maxrss) / 1e3);
  if (a.onet) {
    const std::int64_t queries = 128LL * 128 * 128;
    const double ms = onet_style_ms(ctx, net.config(), queries, 16384);
    std::printf("ONet-style point queries: %lld queries (128^3, one logit each, same decoder blocks, 16384 per "
                "batch, no MISE): %.0f ms of decoder\n",
                static_cast<long long>(queries), ms);
  }
}

}  // namespace

void add_bench_reconstruct_command(CLI::App& bench, const GlobalOptions& global) {
  auto a = std::make_shared<ReconstructBenchArgs>();
  CLI::App* cmd = bench.add_subcommand("reconstruct", "Image-to-mesh time by stage for several ray grids S");
  cmd->add_option("--model", a->model, "Checkpoint")->required()->check(CLI::ExistingFile);
  cmd->add_option("--image", a->image, "Input image")->required()->check(CLI::ExistingFile);
  cmd->add_option("--sizes", a->sizes, "Ray grids S")->delimiter(',');
  cmd->add_option("--repeats", a->repeats, "Timed runs per size")->check(CLI::PositiveNumber);
  cmd->add_option("--grid", a->grid, "Regular grid size for marching cubes");
  cmd->add_flag("!--no-onet", a->onet, "Skip the ONet-style point-query comparison");
  cmd->callback([&global, a] { run(global, *a); });
}

}  // namespace rayonet::tools

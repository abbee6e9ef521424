#include "bench/bench_model.hpp"

#include <algorithm>
#include <chrono>
#include <memory>
#include <random>

#include "core/inference/reconstruct.hpp"
#include "core/io/image.hpp"
#include "core/model/checkpoint.hpp"
#include "core/model/rayonet.hpp"
#include "core/ops/adam.hpp"
#include "core/ops/loss.hpp"

namespace rayonet::bench {

namespace {

// Images per step of a "train<B>" case; 0 for "forward"; throws on anything else.
std::int64_t case_images(const std::string& name) {
  if (name == "forward" || name == "forward_dense") return 0;
  if (name.rfind("train", 0) == 0 && name.size() > 5 &&
      name.find_first_not_of("0123456789", 5) == std::string::npos) {
    const long long b = std::stoll(name.substr(5));
    if (b >= 1 && b <= 4096) return b;
  }
  throw Error("bench model: unknown case '" + name + "' (forward, forward_dense, or train<B> such as train8, train64)");
}

std::vector<float> uniform(std::mt19937& rng, std::size_t n, float lo, float hi) {
  std::uniform_real_distribution<float> dist(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = dist(rng);
  return v;
}

std::unique_ptr<RayONet> make_network(Context& ctx, const ModelBenchOptions& o, const ModelConfig& config) {
  auto net = std::make_unique<RayONet>(ctx, config);
  if (o.model.empty())
    net->weights().initialize(ctx, o.seed);
  else
    load_checkpoint(ctx, o.model, net->weights());
  ctx.finish();
  return net;
}

// Multiply-adds x 2 of the mixer's and decoder's linear layers for one ray (the CBNs'
// per-image gamma and beta and the elementwise work are left out).
double decoder_flops_per_ray(const ModelConfig& c) {
  const double in = c.mixer_in(), h = c.hidden_dim;
  double macs = in * h + h * h + (in != h ? in * h : 0);  // mixer block 0: fc_0, fc_1, shortcut
  macs += (c.mixer_blocks - 1) * 2 * h * h + c.decoder_blocks * 2 * h * h + h * c.samples;
  return 2 * macs;
}

}  // namespace

ModelBenchReport model_benchmarks(Context& ctx, const ModelBenchOptions& o) {
  for (const std::string& name : o.cases) (void)case_images(name);  // reject typos before any work
  ModelBenchReport report;
  report.config = !o.model.empty() ? checkpoint_config(o.model) : o.quick ? ModelConfig::tiny() : ModelConfig{};
  report.weights = o.model.empty() ? "random init (seed " + std::to_string(o.seed) + ")" : o.model;
  report.input = o.image.empty() ? "random (seed " + std::to_string(o.seed) + ")" : o.image;
  report.resolution = o.quick ? 16 : 128;
  report.ray_batch = o.ray_batch > 0 ? o.ray_batch : o.quick ? 64 : ReconstructOptions{}.ray_batch;
  report.train_rays = o.quick ? 64 : 1024;
  const ModelConfig& c = report.config;
  const std::int64_t size = c.image_size, M = c.samples;
  std::mt19937 rng(static_cast<std::mt19937::result_type>(o.seed));

  for (const std::string& name : o.cases) {
    const std::int64_t B = case_images(name);
    std::unique_ptr<RayONet> net = make_network(ctx, o, c);
    report.parameters = net->weights().trainable_count();
    ModelBenchRow row;
    row.name = name;
    if (B == 0) {
      // reconstruct()'s network part on one image (random or o.image): encoder, then S x S rays in batches.
      ReconstructOptions ro;
      ro.resolution = report.resolution;
      ro.ray_batch = report.ray_batch;
      ro.skip_zero_activations = name != "forward_dense";
      const std::vector<float> image =
          o.image.empty() ? uniform(rng, static_cast<std::size_t>(3 * size * size), 0.0f, 1.0f)
                          : to_planar_rgb(read_image(o.image, static_cast<int>(size)));
      row.images = 1;
      row.rays_per_image = static_cast<std::int64_t>(ro.resolution) * ro.resolution;
      row.description = std::string(ro.skip_zero_activations ? "" : "dense products, ") +
                        "eval, 1 image, S = " + std::to_string(ro.resolution) + ": " +
                        std::to_string(row.rays_per_image) + " rays x " + std::to_string(M) + " samples in " +
                        std::to_string(ro.ray_batch) + "-ray batches";
      // Prepared once, as for every image a loaded model reconstructs.
      InferenceNetwork inference(ctx, *net);
      std::vector<double> decoder_ms;  // per call, warm-ups first
      row.timing = time_median(
          [&] {
            double encoder_ms = 0;
            const auto t0 = std::chrono::steady_clock::now();
            (void)query_frustum(ctx, inference, image, ro, {}, &encoder_ms);
            decoder_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() -
                                 encoder_ms);
          },
          o.timing);
      std::vector<double> timed(decoder_ms.end() - o.timing.repeats, decoder_ms.end());
      std::nth_element(timed.begin(), timed.begin() + static_cast<std::ptrdiff_t>(timed.size() / 2), timed.end());
      row.decoder_ms = timed[timed.size() / 2];
      row.decoder_gflops = decoder_flops_per_ray(c) * static_cast<double>(row.rays_per_image) / (row.decoder_ms * 1e6);
      if (o.skip_stats) {
        DecoderInference::SkipCounts counts;
        (void)query_frustum(ctx, inference, image, ro, {}, nullptr, &counts);
        row.skipped_fraction = 1.0 - counts.done_flops / counts.dense_flops;
      }
    } else {
      // One training step as core/train/trainer.cpp takes it, on a synthetic batch that stays
      // on the device (no loading, no upload, no gradient check).
      const std::int64_t T = report.train_rays;
      const std::vector<float> image = uniform(rng, static_cast<std::size_t>(B * 3 * size * size), 0.0f, 1.0f);
      const std::vector<float> points = uniform(rng, static_cast<std::size_t>(B * T * 2), 0.0f, 1.0f);
      const std::vector<float> scales(static_cast<std::size_t>(B), c.default_scale);
      std::vector<float> occupancy(static_cast<std::size_t>(B * T * M));
      std::bernoulli_distribution coin(0.5);
      for (float& y : occupancy) y = coin(rng) ? 1.0f : 0.0f;
      const RayBatch batch = RayBatch::from_host(ctx, size, image, points, scales);
      const Tensor targets = Tensor::from_host(ctx, {B * T, M}, occupancy);
      ModelWeights& w = net->weights();
      Tensor params = w.flat_params(), grads = w.flat_grads();
      OptimizerState optimizer = OptimizerState::zeros(ctx, w);
      Tensor loss = Tensor::empty(ctx, {1});
      AdamConfig adam;
      adam.lr = 1e-4;  // SPEC section 2
      row.images = B;
      row.rays_per_image = T;
      row.description = "train step, B = " + std::to_string(B) + " images x " + std::to_string(T) +
                        " rays x " + std::to_string(M) + " samples: forward, BCE, backward, Adam";
      row.timing = time_median(
          [&] {
            const Tensor logits = net->forward(batch, BatchNormMode::Train);
            bce_with_logits_forward(ctx, logits, targets, loss);
            Tensor dlogits = Tensor::empty(ctx, logits.shape());
            bce_with_logits_backward(ctx, logits, targets, 1.0f, dlogits);
            net->backward(dlogits);
            adam_step(ctx, params, grads, optimizer.m, optimizer.v, ++optimizer.step, adam);
            ctx.finish();
          },
          o.timing);
    }
    report.rows.push_back(row);
  }
  return report;
}

}  // namespace rayonet::bench

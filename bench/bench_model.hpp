// Whole-network timings behind `rayonet bench model`: the eval forward of one image as
// reconstruct() runs it, and training steps on synthetic batches, as medians after warm-up.
// bench/pytorch_compare.py times the same cases on the PyTorch reference network.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bench/harness.hpp"
#include "core/model/config.hpp"

namespace rayonet::bench {

struct ModelBenchOptions {
  BenchOptions timing;
  int ray_batch = 0;  // rays per decoder pass in the forward case; 0: the reconstruct default
  // "forward" and "train<B>" (B images per step, e.g. train8, train64), run in this order.
  std::vector<std::string> cases = {"forward", "train8", "train64"};
  std::string model;        // checkpoint whose weights and config are used; empty: random init
  std::uint64_t seed = 1;   // of the random init and of the synthetic inputs
  // forward cases: this image (PNG or JPEG, read as reconstruct reads it: core/io/image's
  // read_image at the encoder's input size) instead of a random one, since what the zero
  // skipping saves depends on the activations a real object gives; empty: random.
  std::string image;
  // Full size: the default config (or the checkpoint's), S = 128, 1024 rays per image and per
  // ray batch. quick: ModelConfig::tiny() (unless a checkpoint is given), S = 16, 64 rays.
  bool quick = false;
  // forward cases: one more, untimed run that counts the multiply-adds the zero skipping
  // leaves out (DecoderInference::count_skips).
  bool skip_stats = false;
};

struct ModelBenchRow {
  std::string name;         // "forward", "train8", ...
  std::string description;  // the shapes, e.g. "eval, 1 image, S = 128: 16384 rays x 128 samples"
  std::int64_t images = 0, rays_per_image = 0;
  Timing timing;
  // forward only: the median time after the encoder (sampling C_p, mixer and decoder,
  // probabilities back to the host) and the GFLOP/s of the mixer and decoder products in it,
  // counting all dense products (the zero blocks "forward" skips included).
  double decoder_ms = 0, decoder_gflops = 0;
  // forward with skip_stats: the share of the mixer and decoder's multiply-adds skipped; -1 unmeasured.
  double skipped_fraction = -1;
};

struct ModelBenchReport {
  ModelConfig config;
  std::string weights;      // "random init (seed 1)" or the checkpoint path
  std::string input;        // the forward cases' image: "random (seed 1)" or its path
  std::int64_t parameters = 0;
  int resolution = 0, ray_batch = 0, train_rays = 0;
  std::vector<ModelBenchRow> rows;
};

// Throws Error on an unknown case name. Each case gets a fresh network (re-initialised or
// reloaded), so a training case never changes the weights another case runs on.
ModelBenchReport model_benchmarks(Context& ctx, const ModelBenchOptions& options);

}  // namespace rayonet::bench

// rayonet bench model [--json] [--repeats N] [--cases forward,train8,train64] [--model CKPT]
// [--ray-batch N] [--image PNG] [--quick]: the whole network's time, as medians after warm-up (bench/bench_model.hpp):
// the eval forward of one image at S = 128 as reconstruct() runs it (marching cubes not
// included), and training steps at B = 8 and 64 images x 1024 rays on synthetic inputs.
// bench/pytorch_compare.py runs this with --json next to the PyTorch reference.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "bench/bench_model.hpp"
#include "rayonet/version.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

namespace {

struct ModelArgs {
  bool json = false;
  bool quick = false;
  int repeats = 7;
  int warmup = 2;
  std::vector<std::string> cases;
  std::string model;
  std::uint64_t seed = 1;
  int ray_batch = 0;
  bool skip_stats = false;
  std::string image;
};

void run_model(const GlobalOptions& global, const ModelArgs& a) {
  Context ctx(global.device);
  bench::ModelBenchOptions o;
  o.quick = a.quick;
  o.timing.repeats = a.quick ? std::min(a.repeats, 3) : a.repeats;
  o.timing.warmup = a.quick ? 1 : a.warmup;
  o.timing.quick = a.quick;
  if (!a.cases.empty()) o.cases = a.cases;
  o.model = a.model;
  o.seed = a.seed;
  o.ray_batch = a.ray_batch;
  o.skip_stats = a.skip_stats;
  o.image = a.image;
  const bench::ModelBenchReport r = bench::model_benchmarks(ctx, o);

  if (a.json) {
    nlohmann::json out = {{"rayonet_version", RAYONET_VERSION},
                          {"device", ctx.device().name},
                          {"repeats", o.timing.repeats},
                          {"warmup", o.timing.warmup},
                          {"quick", o.quick},
                          {"weights", r.weights},
                          {"input", r.input},
                          {"parameters", r.parameters},
                          {"config", r.config},
                          {"resolution", r.resolution},
                          {"ray_batch", r.ray_batch},
                          {"train_rays_per_image", r.train_rays}};
    out["results"] = nlohmann::json::array();
    for (const auto& row : r.rows)
      out["results"].push_back({{"group", "model"},
                                {"name", row.name},
                                {"description", row.description},
                                {"images", row.images},
                                {"rays_per_image", row.rays_per_image},
                                {"ms", row.timing.median_ms},
                                {"spread", row.timing.spread},
                                {"decoder_ms", row.decoder_ms},
                                {"decoder_gflops", row.decoder_gflops},
                                {"skipped_fraction", row.skipped_fraction}});
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::printf("device: %s; %s, %lld parameters; forward input %s; medians of %d runs after %d warm-up runs\n",
              ctx.device().name.c_str(), r.weights.c_str(), static_cast<long long>(r.parameters), r.input.c_str(),
              o.timing.repeats, o.timing.warmup);
  std::printf("%-10s %12s %8s  %s\n", "case", "ms", "spread", "what");
  for (const auto& row : r.rows)
    std::printf("%-10s %12.2f %7.0f%%  %s\n", row.name.c_str(), row.timing.median_ms, 100 * row.timing.spread,
                row.description.c_str());
  for (const auto& row : r.rows)
    if (row.decoder_ms > 0)
      std::printf("%s: after the encoder %.2f ms, mixer + decoder products at %.1f GFLOP/s%s\n", row.name.c_str(),
                  row.decoder_ms, row.decoder_gflops,
                  row.name == "forward" ? " (dense-equivalent: the skipped zero products counted as done)" : "");
  for (const auto& row : r.rows)
    if (row.skipped_fraction >= 0)
      std::printf("%s: %.1f%% of the mixer and decoder's multiply-adds skipped as zeros (one extra run)\n",
                  row.name.c_str(), 100 * row.skipped_fraction);
}

}  // namespace

void add_bench_model_command(CLI::App& bench, const GlobalOptions& global) {
  auto a = std::make_shared<ModelArgs>();
  CLI::App* cmd = bench.add_subcommand(
      "model", "Whole-network time: eval forward of one image at S = 128, training steps at B = 8 and 64");
  cmd->add_flag("--json", a->json, "Print JSON");
  cmd->add_flag("--quick", a->quick, "Tiny network and shapes, few repeats (a smoke test)");
  cmd->add_option("--repeats", a->repeats, "Timed runs per case (the median is reported)")->check(CLI::PositiveNumber);
  cmd->add_option("--warmup", a->warmup, "Untimed runs per case first")->check(CLI::NonNegativeNumber);
  cmd->add_option("--cases", a->cases, "Cases: forward, train<B> (default forward,train8,train64)")->delimiter(',');
  cmd->add_option("--model", a->model, "Checkpoint to time (default: the full-size network, random init)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--ray-batch", a->ray_batch, "Rays per decoder pass in the forward case (default: reconstruct's)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--image", a->image, "Forward cases: this image instead of a random one (read as reconstruct reads it)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--seed", a->seed, "Seed of the random init and the synthetic inputs");
  cmd->add_flag("--skip-stats", a->skip_stats,
                "Forward cases: count the multiply-adds skipped as zeros (one more, untimed run)");
  cmd->callback([&global, a] { run_model(global, *a); });
}

}  // namespace rayonet::tools

// rayonet bench kernels [--json] [--quick]: GFLOP/s of our kernels next to OpenBLAS on the
// same shapes, as medians of repeated runs in this one process, each also as a share of the
// device's measured fp32 FMA peak.
// rayonet bench data --data DIR: how fast the scheduler delivers training batches (no device).
// rayonet bench train --data DIR [--batch B]: training step time and its breakdown.
// rayonet bench model: whole-network time on synthetic inputs (tools/cmd_bench_model.cpp).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "bench/harness.hpp"
#include "core/data/scheduler.hpp"
#include "core/train/trainer.hpp"
#include "rayonet/version.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

namespace {

using bench::median;

struct BenchArgs {
  bool json = false;
  bool quick = false;
  int repeats = 7;
  std::vector<std::string> only;
};

void run_kernels(const GlobalOptions& global, const BenchArgs& args) {
  Context ctx(global.device);
  bench::BenchOptions options;
  options.quick = args.quick;
  options.repeats = args.quick ? 3 : args.repeats;
  options.warmup = args.quick ? 1 : 2;

  const auto wanted = [&](const std::string& group) {
    if (args.only.empty()) return true;
    for (const auto& o : args.only)
      if (group.rfind(o, 0) == 0) return true;
    return false;
  };
  const double peak = bench::fma_peak_gflops(ctx, options);
  const auto share_of_peak = [peak](double gflops) { return peak > 0 ? gflops / peak : 0.0; };
  std::vector<bench::BenchResult> rows;
  if (wanted("gemm"))
    for (auto& r : bench::gemm_benchmarks(ctx, options)) rows.push_back(r);
  if (wanted("conv2d"))
    for (auto& r : bench::conv2d_benchmarks(ctx, options)) rows.push_back(r);

  if (args.json) {
    nlohmann::json out = {{"rayonet_version", RAYONET_VERSION},
                          {"device", ctx.device().name},
                          {"repeats", options.repeats},
                          {"reference_threads", bench::reference_threads()},
                          {"fma_peak_gflops", peak}};
    out["results"] = nlohmann::json::array();
    for (const auto& r : rows)
      out["results"].push_back({{"group", r.group},
                                {"name", r.name},
                                {"flops", r.flops},
                                {"ms", r.ours_ms},
                                {"spread", r.ours_spread},
                                {"gflops", r.ours_gflops()},
                                {"reference", r.reference},
                                {"reference_ms", r.reference_ms},
                                {"reference_gflops", r.reference_gflops()},
                                {"ratio_of_reference", r.reference_ms > 0 ? r.reference_ms / r.ours_ms : 0.0},
                                {"share_of_peak", share_of_peak(r.ours_gflops())},
                                {"reference_share_of_peak", share_of_peak(r.reference_gflops())}});
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::printf("device: %s; fp32 FMA peak %.1f GFLOP/s (kernels/fma_peak.cl); reference: OpenBLAS with %d threads; "
              "medians of %d runs\n",
              ctx.device().name.c_str(), peak, bench::reference_threads(), options.repeats);
  std::printf("%-16s %-44s %10s %9s %6s %8s %10s %9s %6s %7s\n", "group", "case", "ms", "GFLOP/s", "peak", "spread",
              "ref ms", "ref GF/s", "peak", "ours/ref");
  for (const auto& r : rows)
    std::printf("%-16s %-44s %10.3f %9.1f %5.0f%% %7.0f%% %10.3f %9.1f %5.0f%% %6.0f%%\n", r.group.c_str(),
                r.name.c_str(), r.ours_ms, r.ours_gflops(), 100 * share_of_peak(r.ours_gflops()), 100 * r.ours_spread,
                r.reference_ms, r.reference_gflops(), 100 * share_of_peak(r.reference_gflops()), 100 * r.ratio());
}

struct DataBenchArgs {
  std::string data, config;
  int batch = 64, rays = 1024, workers = 2, batches = 20, image_size = 224;
  std::int64_t steps = 10;
  std::vector<std::string> overrides;
};

// The scheduler alone: batches of the train split as fast as the workers make them.
void run_data(const DataBenchArgs& a) {
  data::SchedulerOptions o;
  o.batch_images = a.batch;
  o.rays_per_image = a.rays;
  o.image_size = a.image_size;
  o.workers = a.workers;
  o.queue_batches = std::max(2, a.workers);
  data::BatchScheduler scheduler(data::list_split(a.data, "train"), o);
  (void)scheduler.next();  // warm-up: threads started, files in the page cache
  std::vector<double> per_batch;
  auto t = std::chrono::steady_clock::now();
  for (int b = 0; b < a.batches; ++b) {
    (void)scheduler.next();
    const auto now = std::chrono::steady_clock::now();
    per_batch.push_back(std::chrono::duration<double>(now - t).count());
    t = now;
  }
  const double s = median(per_batch);
  std::printf("scheduler: %d batches of %d images x %d rays (images resized to %d), %d workers\n", a.batches, a.batch,
              a.rays, a.image_size, a.workers);
  std::printf("median %.3f s per batch: %.0f images/s, %.0f rays/s\n", s, a.batch / s,
              static_cast<double>(a.batch) * a.rays / s);
}

// Training steps on the device in a scratch run folder: the median step time and the mean
// time of each phase.
void run_train_bench(const GlobalOptions& global, const DataBenchArgs& a) {
  TrainConfig c = a.config.empty() ? TrainConfig{} : load_train_config(a.config);
  c.train.batch_images = a.batch;
  c.train.rays_per_image = a.rays;
  c.train.workers = a.workers;
  c.train.steps = a.steps;
  c.train.val_every = c.train.checkpoint_every = static_cast<int>(a.steps + 1);  // neither happens
  apply_overrides(c, a.overrides);
  const std::filesystem::path run =
      std::filesystem::temp_directory_path() / ("rayonet-bench-train-" + std::to_string(::getpid()));
  std::filesystem::remove_all(run);
  Context ctx(global.device);
  std::vector<double> steps;
  TrainSummary summary;
  {
    TrainingRun trainer(ctx, c, a.data, run.string());
    auto t = std::chrono::steady_clock::now();
    summary = trainer.run([&](const StepReport&) {
      const auto now = std::chrono::steady_clock::now();
      steps.push_back(std::chrono::duration<double>(now - t).count());
      t = now;
    });
  }
  std::filesystem::remove_all(run);
  const std::vector<double> timed(steps.begin() + std::min<std::ptrdiff_t>(2, static_cast<std::ptrdiff_t>(steps.size()) - 1), steps.end());
  const double s = median(timed);
  const StepTimes& t = summary.times;
  const double n = static_cast<double>(t.steps);
  std::printf("device: %s; B = %d images x %d rays; %zu timed steps after 2 warm-up steps\n", ctx.device().name.c_str(),
              a.batch, a.rays, timed.size());
  std::printf("median step %.3f s: %.2f images/s, %.0f rays/s\n", s, a.batch / s, static_cast<double>(a.batch) * a.rays / s);
  std::printf("mean per step over all %lld steps: data wait %.3f, upload %.3f, forward %.3f, loss %.3f, backward %.3f, "
              "checks %.3f, Adam %.3f s (data wait share %.1f%%)\n",
              static_cast<long long>(t.steps), t.data_wait / n, t.upload / n, t.forward / n, t.loss / n,
              t.backward / n, t.check / n, t.optimizer / n,
              100 * t.data_wait / (t.data_wait + t.upload + t.forward + t.loss + t.backward + t.check + t.optimizer));
  std::printf("of which encoder forward %.3f, mixer+decoder forward %.3f, mixer+decoder backward %.3f, encoder "
              "backward %.3f s\n",
              t.encoder_forward / n, t.decoder_forward / n, t.decoder_backward / n, t.encoder_backward / n);
}

}  // namespace

void add_bench_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd = app.add_subcommand("bench", "Benchmarks");
  cmd->require_subcommand(1);
  auto args = std::make_shared<BenchArgs>();
  CLI::App* kernels = cmd->add_subcommand("kernels", "GFLOP/s of the kernels against OpenBLAS on the model's shapes");
  kernels->add_flag("--json", args->json, "Print JSON");
  kernels->add_flag("--quick", args->quick, "Small shapes and few repeats (a smoke test)");
  kernels->add_option("--repeats", args->repeats, "Timed runs per case (the median is reported)")->check(CLI::PositiveNumber);
  kernels->add_option("--only", args->only, "Only these groups (gemm, conv2d)");
  kernels->callback([&global, args] { run_kernels(global, *args); });
  kernels->fallthrough();

  auto d = std::make_shared<DataBenchArgs>();
  CLI::App* data_cmd = cmd->add_subcommand("data", "Training batches per second from the scheduler alone (no device)");
  data_cmd->add_option("--data", d->data, "Prepared dataset")->required();
  data_cmd->add_option("--batch", d->batch, "Images per batch");
  data_cmd->add_option("--rays", d->rays, "Rays per image");
  data_cmd->add_option("--workers", d->workers, "Loader threads");
  data_cmd->add_option("--batches", d->batches, "Timed batches");
  data_cmd->add_option("--image-size", d->image_size, "Encoder input size");
  data_cmd->callback([d] { run_data(*d); });

  CLI::App* train_cmd = cmd->add_subcommand("train", "Training step time and its breakdown on the device");
  train_cmd->add_option("--data", d->data, "Prepared dataset")->required();
  train_cmd->add_option("--config", d->config, "Training config (default: SPEC values, full-size network)");
  train_cmd->add_option("--batch", d->batch, "Images per step");
  train_cmd->add_option("--rays", d->rays, "Rays per image");
  train_cmd->add_option("--workers", d->workers, "Loader threads");
  train_cmd->add_option("--steps", d->steps, "Steps (the first two are warm-up)");
  train_cmd->add_option("--set", d->overrides, "Config overrides, section.key=value");
  train_cmd->callback([&global, d] { run_train_bench(global, *d); });

  add_bench_model_command(*cmd, global);
  add_bench_reconstruct_command(*cmd, global);
}

}  // namespace rayonet::tools

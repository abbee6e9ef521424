// rayonet bench kernels [--json] [--quick]: GFLOP/s of our kernels next to OpenBLAS on the
// same shapes, as medians of repeated runs in this one process.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "bench/harness.hpp"
#include "rayonet/version.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

namespace {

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
  std::vector<bench::BenchResult> rows;
  if (wanted("gemm"))
    for (auto& r : bench::gemm_benchmarks(ctx, options)) rows.push_back(r);
  if (wanted("conv2d"))
    for (auto& r : bench::conv2d_benchmarks(ctx, options)) rows.push_back(r);

  if (args.json) {
    nlohmann::json out = {{"rayonet_version", RAYONET_VERSION},
                          {"device", ctx.device().name},
                          {"repeats", options.repeats},
                          {"reference_threads", bench::reference_threads()}};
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
                                {"ratio_of_reference", r.reference_ms > 0 ? r.reference_ms / r.ours_ms : 0.0}});
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::printf("device: %s; reference: OpenBLAS with %d threads; medians of %d runs\n", ctx.device().name.c_str(),
              bench::reference_threads(), options.repeats);
  std::printf("%-16s %-44s %10s %9s %8s %10s %9s %7s\n", "group", "case", "ms", "GFLOP/s", "spread", "ref ms",
              "ref GF/s", "ours/ref");
  for (const auto& r : rows)
    std::printf("%-16s %-44s %10.3f %9.1f %7.0f%% %10.3f %9.1f %6.0f%%\n", r.group.c_str(), r.name.c_str(), r.ours_ms,
                r.ours_gflops(), 100 * r.ours_spread, r.reference_ms, r.reference_gflops(), 100 * r.ratio());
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
}

}  // namespace rayonet::tools

// rayonet selftest: builds and runs a kernel on the selected device and checks its result.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/ops/kernel_args.hpp"
#include "runtime/context.hpp"
#include "runtime/kernel_launch.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

void add_selftest_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd = app.add_subcommand("selftest", "Compile and run a kernel on the device and verify the result");
  cmd->callback([&global] {
    using clock = std::chrono::steady_clock;
    Context ctx(global.device);
    std::printf("device: [%d] %s (%s)\n", ctx.device().index, ctx.device().name.c_str(),
                ctx.device().platform_name.c_str());

    const int n = 1 << 20;
    std::vector<float> x(n), y(n);
    for (int i = 0; i < n; ++i) {
      x[i] = 0.001f * static_cast<float>(i % 1000);
      y[i] = 1.0f - 0.5f * static_cast<float>(i % 7);
    }
    auto t0 = clock::now();
    cl_kernel k = ctx.kernel("selftest.cl", "saxpy");
    auto t1 = clock::now();
    Buffer<float> dx = ctx.upload(x), dy = ctx.upload(y);
    launch(ctx, k, {static_cast<size_t>(n)}, {256},
           KernelArgs().arg("n", n).arg("a", 2.5f).arg("x", operand(dx)).arg("y", operand(dy)).list());
    ctx.finish();
    auto t2 = clock::now();
    const std::vector<float> out = ctx.download(dy);
    int bad = 0;
    for (int i = 0; i < n; ++i)
      if (std::fabs(out[i] - std::fma(2.5f, x[i], y[i])) > 1e-6f) ++bad;
    const auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    const auto stats = ctx.programs().stats();
    std::printf("saxpy on %d floats: %s (program %.1f ms, %s; kernel %.2f ms)\n", n, bad ? "FAILED" : "ok",
                ms(t0, t1), stats.disk_hits ? "from disk cache" : "compiled", ms(t1, t2));
    if (bad) throw Error("selftest: " + std::to_string(bad) + " of " + std::to_string(n) + " results are wrong");
  });
}

}  // namespace rayonet::tools

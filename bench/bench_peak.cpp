// The device's fp32 FMA peak (kernels/fma_peak.cl), the ceiling `bench kernels` reports
// each kernel against.
#include <algorithm>
#include <cstddef>
#include <string>

#include "bench/harness.hpp"
#include "core/ops/kernel_args.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet::bench {

namespace {

// The kernel's CHAINS values tried: enough independent chains to cover the FMA latency, few
// enough that they and the two operands stay in the vector registers (AVX-512's 32 hold 8
// float16 chains; AVX2's 16 registers hold 6, and spill 8: 97 against 179 GFLOP/s on a 2-core
// AMD EPYC). The peak is the fastest.
constexpr int kChainCounts[] = {4, 6, 8};

double fma_rate_gflops(Context& ctx, const BenchOptions& options, int chains) {
  cl_kernel k = ctx.kernel("fma_peak.cl", "fma_peak", "-DCHAINS=" + std::to_string(chains));
  // Enough work-items for every compute unit (a GPU needs many per unit to hide latency);
  // a CPU device runs 16-item groups as one vectorised loop per core.
  const DeviceInfo& d = ctx.device();
  const std::size_t local = d.is_gpu ? 256 : 16;
  const std::size_t global = std::max<std::size_t>(1, d.compute_units) * (d.is_gpu ? 8192 : 512);
  Buffer<float> out = ctx.alloc<float>(global);
  const auto run = [&](int iterations) {
    launch(ctx, k, {global}, {local},
           KernelArgs().arg("iterations", iterations).arg("a", 0.999f).arg("b", 0.001f).arg("out", out).list());
    ctx.finish();
  };
  // Iterations for a run of at least 50 ms (20 ms for --quick), so that launch costs and
  // waking the driver's threads do not count (runs of 2 ms measured half the rate on PoCL).
  const double target_ms = options.quick ? 20 : 50;
  int iterations = 1024;
  for (;;) {
    const Timing t = time_median([&] { run(iterations); }, BenchOptions{0, 1, options.quick});
    if (t.median_ms >= target_ms || iterations >= (1 << 24)) break;
    iterations *= 2;
  }
  const Timing t = time_median([&] { run(iterations); }, options);
  const double flops = 2.0 * 16 * chains * static_cast<double>(iterations) * static_cast<double>(global);
  return flops / (t.median_ms * 1e6);
}

}  // namespace

double fma_peak_gflops(Context& ctx, const BenchOptions& options) {
  double best = 0;
  for (const int chains : kChainCounts) best = std::max(best, fma_rate_gflops(ctx, options, chains));
  return best;
}

}  // namespace rayonet::bench

// Timing for benchmarks: medians of repeated runs after warm-up, and one result row per
// case that compares our kernel with a reference (OpenBLAS) on the same shape.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "runtime/context.hpp"

namespace rayonet::bench {

struct BenchOptions {
  int warmup = 2;
  int repeats = 7;
  bool quick = false;  // smaller shapes and fewer repeats, for smoke tests
};

struct BenchResult {
  std::string group;      // "gemm", "conv2d_forward", ...
  std::string name;       // the shape, e.g. "16384x256x256 NN"
  double flops = 0;       // floating-point operations per run
  double ours_ms = 0;     // median over repeats
  double ours_spread = 0; // (max - min) / median over repeats
  std::string reference;  // e.g. "openblas sgemm"; empty when there is none
  double reference_ms = 0;

  double ours_gflops() const { return flops / (ours_ms * 1e6); }
  double reference_gflops() const { return reference_ms > 0 ? flops / (reference_ms * 1e6) : 0; }
  double ratio() const { return reference_ms > 0 ? reference_ms / ours_ms : 0; }  // >1: we are faster
};

struct Timing {
  double median_ms = 0;
  double spread = 0;
};

// The median of v (the mean of the middle two for an even count); 0 for none.
double median(std::vector<double> v);

// Runs fn warmup times, then repeats times, and returns the median wall time of one run.
// fn must finish its device work before it returns (call ctx.finish()).
Timing time_median(const std::function<void()>& fn, const BenchOptions& options);

// Times our side (device work, finished by a ctx.finish() after each run) and the host
// reference with time_median, into r's ours_ms, ours_spread and reference_ms.
void time_against_reference(BenchResult& r, Context& ctx, const std::function<void()>& ours,
                            const std::function<void()>& reference, const BenchOptions& options);

// The device's fp32 FMA rate in GFLOP/s (kernels/fma_peak.cl): the ceiling of every kernel.
double fma_peak_gflops(Context& ctx, const BenchOptions& options);

// Each group of benchmarks is a function that returns its rows.
std::vector<BenchResult> gemm_benchmarks(Context& ctx, const BenchOptions& options);
std::vector<BenchResult> conv2d_benchmarks(Context& ctx, const BenchOptions& options);

// n values uniform in [-1, 1) from a fixed seed.
std::vector<float> random_vector(std::size_t n, unsigned seed);

// Number of threads OpenBLAS uses (all cores unless OPENBLAS_NUM_THREADS says otherwise).
int reference_threads();

}  // namespace rayonet::bench

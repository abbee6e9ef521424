// Conv2d benchmarks (filled in with the conv2d kernels).
#include "bench/harness.hpp"

namespace rayonet::bench {

std::vector<BenchResult> conv2d_benchmarks(Context&, const BenchOptions&) { return {}; }

}  // namespace rayonet::bench

#include "bench/harness.hpp"

#include <cblas.h>

#include <algorithm>
#include <chrono>
#include <random>

namespace rayonet::bench {

Timing time_median(const std::function<void()>& fn, const BenchOptions& options) {
  for (int i = 0; i < options.warmup; ++i) fn();
  std::vector<double> ms;
  for (int i = 0; i < std::max(1, options.repeats); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  Timing t;
  t.median_ms = ms[ms.size() / 2];
  t.spread = t.median_ms > 0 ? (ms.back() - ms.front()) / t.median_ms : 0;
  return t;
}

std::vector<float> random_vector(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> dist(-1.0f, 1.0f);
  std::vector<float> v(n);
  for (float& x : v) x = dist(rng);
  return v;
}

int reference_threads() { return openblas_get_num_threads(); }

}  // namespace rayonet::bench

#include "bench/harness.hpp"

#include <cblas.h>

#include <algorithm>
#include <chrono>
#include <random>

namespace rayonet::bench {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

Timing time_median(const std::function<void()>& fn, const BenchOptions& options) {
  for (int i = 0; i < options.warmup; ++i) fn();
  std::vector<double> ms;
  for (int i = 0; i < std::max(1, options.repeats); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  Timing t;
  t.median_ms = median(ms);
  const auto [fastest, slowest] = std::minmax_element(ms.begin(), ms.end());
  t.spread = t.median_ms > 0 ? (*slowest - *fastest) / t.median_ms : 0;
  return t;
}

void time_against_reference(BenchResult& r, Context& ctx, const std::function<void()>& ours,
                            const std::function<void()>& reference, const BenchOptions& options) {
  const Timing t = time_median(
      [&] {
        ours();
        ctx.finish();
      },
      options);
  r.ours_ms = t.median_ms;
  r.ours_spread = t.spread;
  r.reference_ms = time_median(reference, options).median_ms;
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

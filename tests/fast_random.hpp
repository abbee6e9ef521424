// Large seeded inputs, quickly: a linear congruential generator is some 20x faster than
// std::mt19937 with a distribution, which matters for inputs of 16 M values in a test that
// should finish in a second. Fine for test data, not for statistics.
#pragma once

#include <cstdint>
#include <vector>

namespace rayonet::testing {

inline std::vector<float> fast_random_vector(std::size_t n, std::uint32_t seed, float lo = -1.0f, float hi = 1.0f) {
  std::vector<float> v(n);
  std::uint32_t s = seed * 2654435761u + 1u;
  const float scale = (hi - lo) / 16777216.0f;
  for (float& x : v) {
    s = s * 1664525u + 1013904223u;
    x = lo + static_cast<float>(s >> 8) * scale;  // the top 24 bits: uniform in [lo, hi)
  }
  return v;
}

}  // namespace rayonet::testing

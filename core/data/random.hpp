// Seeded randomness for dataset generation that gives the same numbers with every standard
// library: std::mt19937_64's output sequence is fixed by the standard, the distributions
// (std::uniform_real_distribution, std::shuffle) are not, so we map its bits ourselves.
#pragma once

#include <cstdint>
#include <random>
#include <string>

namespace rayonet::data {

// FNV-1a of `name` mixed with `seed`: a per-object seed that depends only on the run's seed
// and the object's name, never on the order or thread that processes it.
inline std::uint64_t derive_seed(std::uint64_t seed, const std::string& name) {
  std::uint64_t h = 1469598103934665603ull ^ seed;
  for (unsigned char c : name) h = (h ^ c) * 1099511628211ull;
  return h ^ (h >> 29);  // FNV's low bits mix poorly; fold the high ones in
}

// Uniform in [0, 1) with 53 random bits.
inline double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1p-53; }

inline double uniform(std::mt19937_64& rng, double lo, double hi) { return lo + (hi - lo) * uniform01(rng); }

// Uniform integer in [0, n), n > 0 (the modulo bias is below 2^-40 for the sizes used here).
inline std::uint64_t uniform_index(std::mt19937_64& rng, std::uint64_t n) { return rng() % n; }

}  // namespace rayonet::data

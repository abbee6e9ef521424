// Host references for the per-channel reductions, in double: a tensor seen as
// [outer, channels, inner], reduced over outer and inner for each channel.
#pragma once

#include <cstdint>
#include <vector>

namespace rayonet::reference {

struct Moments {
  std::vector<double> mean, var;  // var is biased (divided by the count)
};

// Two-pass mean and variance per channel.
inline Moments channel_moments(const std::vector<float>& x, std::int64_t outer, std::int64_t channels,
                               std::int64_t inner) {
  const auto at = [&](std::int64_t o, std::int64_t c, std::int64_t i) {
    return static_cast<double>(x[static_cast<std::size_t>((o * channels + c) * inner + i)]);
  };
  const double n = static_cast<double>(outer * inner);
  Moments m{std::vector<double>(static_cast<std::size_t>(channels)),
            std::vector<double>(static_cast<std::size_t>(channels))};
  for (std::int64_t c = 0; c < channels; ++c) {
    double s = 0;
    for (std::int64_t o = 0; o < outer; ++o)
      for (std::int64_t i = 0; i < inner; ++i) s += at(o, c, i);
    const double mean = s / n;
    double ss = 0;
    for (std::int64_t o = 0; o < outer; ++o)
      for (std::int64_t i = 0; i < inner; ++i) ss += (at(o, c, i) - mean) * (at(o, c, i) - mean);
    m.mean[static_cast<std::size_t>(c)] = mean;
    m.var[static_cast<std::size_t>(c)] = ss / n;
  }
  return m;
}

struct Sums {
  std::vector<double> a, ab;  // sum of a, sum of a * (b - shift[c])
};

inline Sums channel_sums(const std::vector<float>& a, const std::vector<float>& b, const std::vector<float>& shift,
                         std::int64_t outer, std::int64_t channels, std::int64_t inner) {
  Sums s{std::vector<double>(static_cast<std::size_t>(channels)),
         std::vector<double>(static_cast<std::size_t>(channels))};
  for (std::int64_t o = 0; o < outer; ++o)
    for (std::int64_t c = 0; c < channels; ++c)
      for (std::int64_t i = 0; i < inner; ++i) {
        const auto k = static_cast<std::size_t>((o * channels + c) * inner + i);
        const auto cc = static_cast<std::size_t>(c);
        s.a[cc] += a[k];
        s.ab[cc] += static_cast<double>(a[k]) * (static_cast<double>(b[k]) - shift[cc]);
      }
  return s;
}

}  // namespace rayonet::reference

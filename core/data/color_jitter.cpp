#include "core/data/color_jitter.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "runtime/error.hpp"

namespace rayonet::data {

namespace {

float clamp01(double v) { return static_cast<float>(std::clamp(v, 0.0, 1.0)); }

double luma(double r, double g, double b) { return 0.299 * r + 0.587 * g + 0.114 * b; }

}  // namespace

void ColorJitter::validate() const {
  const auto in = [](const char* name, float v, float hi) {
    if (!(v >= 0 && v <= hi))
      throw Error(std::string("colour jitter: ") + name + " = " + std::to_string(v) + ", must lie in [0, " +
                  std::to_string(hi) + "]");
  };
  in("brightness", brightness, 1);
  in("contrast", contrast, 1);
  in("saturation", saturation, 1);
  in("hue", hue, 0.5f);
}

JitterFactors draw_jitter_factors(const ColorJitter& jitter, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  JitterFactors f;
  f.brightness = static_cast<float>(std::max(0.0, 1 + jitter.brightness * unit(rng)));
  f.contrast = static_cast<float>(1 + jitter.contrast * unit(rng));
  f.saturation = static_cast<float>(1 + jitter.saturation * unit(rng));
  f.hue = static_cast<float>(jitter.hue * unit(rng));
  return f;
}

void apply_color_jitter(std::vector<float>& planar, const JitterFactors& f) {
  if (planar.size() % 3 != 0) throw Error("colour jitter: a planar RGB image has 3 equal planes");
  const std::size_t n = planar.size() / 3;
  float* r = planar.data();
  float* g = r + n;
  float* b = g + n;
  for (std::size_t i = 0; i < n; ++i) {
    r[i] = clamp01(f.brightness * double{r[i]});
    g[i] = clamp01(f.brightness * double{g[i]});
    b[i] = clamp01(f.brightness * double{b[i]});
  }
  double mean = 0;
  for (std::size_t i = 0; i < n; ++i) mean += luma(r[i], g[i], b[i]);
  mean /= static_cast<double>(std::max<std::size_t>(n, 1));
  const double c = f.contrast, s = f.saturation;
  const double turn = 6.283185307179586 * f.hue;  // radians
  const double cos_h = std::cos(turn), sin_h = std::sin(turn);
  for (std::size_t i = 0; i < n; ++i) {
    double x[3] = {r[i], g[i], b[i]};
    for (double& v : x) v = clamp01(c * v + (1 - c) * mean);
    const double y = luma(x[0], x[1], x[2]);
    for (double& v : x) v = clamp01(s * v + (1 - s) * y);
    // The hue: a rotation about the grey axis (1, 1, 1) (Rodrigues' formula), so greys stay.
    const double m = (x[0] + x[1] + x[2]) / 3, k = sin_h / std::sqrt(3.0);
    r[i] = clamp01(cos_h * x[0] + (1 - cos_h) * m + k * (x[2] - x[1]));
    g[i] = clamp01(cos_h * x[1] + (1 - cos_h) * m + k * (x[0] - x[2]));
    b[i] = clamp01(cos_h * x[2] + (1 - cos_h) * m + k * (x[1] - x[0]));
  }
}

}  // namespace rayonet::data

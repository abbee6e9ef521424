// Colour jitter (core/data/color_jitter) against its formulas on pixels whose answers are
// known, and in the scheduler: training batches get jittered images with the same views and
// rays as without; validation batches are untouched.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/data/color_jitter.hpp"
#include "core/data/scheduler.hpp"
#include "runtime/error.hpp"
#include "tests/data/dataset_fixture.hpp"

namespace rayonet::data {

namespace {

// Planar [3, pixels] from interleaved RGB triples.
std::vector<float> planar(const std::vector<std::array<float, 3>>& pixels) {
  const std::size_t n = pixels.size();
  std::vector<float> p(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t c = 0; c < 3; ++c) p[c * n + i] = pixels[i][c];
  return p;
}

void expect_pixel(const std::vector<float>& p, std::size_t i, double r, double g, double b) {
  const std::size_t n = p.size() / 3;
  EXPECT_NEAR(p[i], r, 1e-6) << "pixel " << i;
  EXPECT_NEAR(p[n + i], g, 1e-6) << "pixel " << i;
  EXPECT_NEAR(p[2 * n + i], b, 1e-6) << "pixel " << i;
}

const std::vector<std::array<float, 3>> kPixels = {{1, 0, 0}, {0.2f, 0.4f, 0.6f}, {0.5f, 0.5f, 0.5f}, {0.9f, 0.8f, 0.1f}};

double luma(const std::array<float, 3>& x) { return 0.299 * x[0] + 0.587 * x[1] + 0.114 * x[2]; }

}  // namespace

TEST(ColorJitter, IdentityFactorsLeaveTheImageAsItIs) {
  std::vector<float> p = planar(kPixels);
  const std::vector<float> before = p;
  apply_color_jitter(p, JitterFactors{});
  EXPECT_EQ(p, before);
}

TEST(ColorJitter, EachFactorDoesWhatItsFormulaSays) {
  std::vector<float> p = planar(kPixels);
  apply_color_jitter(p, {0.5f, 1, 1, 0});  // brightness: halved
  expect_pixel(p, 1, 0.1, 0.2, 0.3);

  p = planar(kPixels);
  apply_color_jitter(p, {1.5f, 1, 1, 0});  // brightness, clamped at 1
  expect_pixel(p, 3, 1.0, 1.0, 0.15);

  p = planar(kPixels);
  apply_color_jitter(p, {1, 0, 1, 0});  // contrast 0: every pixel the image's mean luma
  double mean = 0;
  for (const auto& x : kPixels) mean += luma(x) / kPixels.size();
  for (std::size_t i = 0; i < kPixels.size(); ++i) expect_pixel(p, i, mean, mean, mean);

  p = planar(kPixels);
  apply_color_jitter(p, {1, 1, 0, 0});  // saturation 0: each pixel its own luma
  for (std::size_t i = 0; i < kPixels.size(); ++i) {
    const double y = luma(kPixels[i]);
    expect_pixel(p, i, y, y, y);
  }

  p = planar(kPixels);
  apply_color_jitter(p, {1, 1, 1, 1.0f / 3});  // a third of a turn: red to green, grey stays
  expect_pixel(p, 0, 0, 1, 0);
  expect_pixel(p, 2, 0.5, 0.5, 0.5);
  expect_pixel(p, 1, 0.6, 0.2, 0.4);  // (r, g, b) -> (b, r, g)
}

TEST(ColorJitter, DrawsStayInTheirRangesAndZeroStrengthIsIdentity) {
  std::mt19937_64 rng(5);
  const JitterFactors none = draw_jitter_factors(ColorJitter{}, rng);
  EXPECT_EQ(none.brightness, 1);
  EXPECT_EQ(none.contrast, 1);
  EXPECT_EQ(none.saturation, 1);
  EXPECT_EQ(none.hue, 0);
  const ColorJitter j{0.4f, 0.3f, 0.2f, 0.05f};
  bool varied = false;
  for (int i = 0; i < 200; ++i) {
    const JitterFactors f = draw_jitter_factors(j, rng);
    EXPECT_GE(f.brightness, 0.6f);
    EXPECT_LE(f.brightness, 1.4f);
    EXPECT_GE(f.contrast, 0.7f);
    EXPECT_LE(f.contrast, 1.3f);
    EXPECT_GE(f.saturation, 0.8f);
    EXPECT_LE(f.saturation, 1.2f);
    EXPECT_LE(std::abs(f.hue), 0.05f);
    varied = varied || std::abs(f.brightness - 1) > 0.2f;
  }
  EXPECT_TRUE(varied);
  EXPECT_THROW((ColorJitter{1.5f, 0, 0, 0}.validate()), Error);
  EXPECT_THROW((ColorJitter{0, 0, 0, 0.6f}.validate()), Error);
  EXPECT_THROW((ColorJitter{0, -0.1f, 0, 0}.validate()), Error);
}

TEST(ColorJitter, TrainingBatchesAreJitteredValidationBatchesAreNot) {
  testing::TinyDataset ds(2, 4, 3, 100);
  const auto objects = list_split(ds.dir(), "train");
  SchedulerOptions o;
  o.batch_images = 2;
  o.rays_per_image = 30;
  o.image_size = 32;
  o.seed = 1;
  o.workers = 1;
  const auto first_batches = [&](const SchedulerOptions& options) {
    BatchScheduler s(objects, options);
    std::vector<HostBatch> b;
    for (int i = 0; i < 3; ++i) b.push_back(*s.next());
    return b;
  };
  const std::vector<HostBatch> plain = first_batches(o);
  o.color_jitter = {0.4f, 0.4f, 0.4f, 0.1f};
  const std::vector<HostBatch> jittered = first_batches(o), again = first_batches(o);
  for (std::size_t i = 0; i < plain.size(); ++i) {
    EXPECT_EQ(jittered[i].object, plain[i].object);
    EXPECT_EQ(jittered[i].view, plain[i].view);
    EXPECT_EQ(jittered[i].ray, plain[i].ray);
    EXPECT_EQ(jittered[i].occupancy, plain[i].occupancy);
    EXPECT_NE(jittered[i].image, plain[i].image);
    EXPECT_EQ(jittered[i].image, again[i].image);  // a pure function of seed and stream slot
  }
  o.train = false;
  SchedulerOptions unjittered = o;
  unjittered.color_jitter = {};
  EXPECT_EQ(first_batches(o)[0].image, first_batches(unjittered)[0].image);
}

}  // namespace rayonet::data

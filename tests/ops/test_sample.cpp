#include <algorithm>
#include <cmath>

#include "core/ops/sample.hpp"
#include "tests/reference/normalize.hpp"
#include "tests/reference/numeric_grad.hpp"
#include "tests/reference/sample.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

// Random (u, v) in [-0.05, 1.05]^2 (outside [0, 1] tests the border clamp), with the first
// rays of every image pinned to the corners, edges and exact pixel positions, and a cluster of
// identical rays so that some pixels have long gather lists.
std::vector<float> ray_coords(int batch, int rays, std::uint32_t seed) {
  std::vector<float> c = testing::random_vector(static_cast<std::size_t>(batch) * rays * 2, seed, -0.05f, 1.05f);
  const float pinned[][2] = {{0, 0},         {1, 1},         {0, 1},        {1, 0},        {0.5f, 0.5f},
                             {-0.01f, 0.3f}, {1.02f, -0.2f}, {0.25f, 1.0f}, {1.0f, 0.75f}, {0.999f, 0.001f}};
  for (int b = 0; b < batch; ++b)
    for (int t = 0; t < rays; ++t) {
      float* uv = &c[2 * (static_cast<std::size_t>(b) * rays + t)];
      if (t < 10) {
        uv[0] = pinned[t][0];
        uv[1] = pinned[t][1];
      } else if (t < 20) {
        uv[0] = 0.3f;
        uv[1] = 0.6f;
      }
    }
  return c;
}

}  // namespace

struct SampleCase {
  int batch, channels, height, width, rays;
};

class SampleTest : public ::testing::TestWithParam<SampleCase> {};

// Forward: fp32 positions are off by up to ~2 * size * 2^-24 pixels, which moves a weight by as
// much; values in [-1, 1] differ by up to 2 between neighbours: atol 4 * size * 2^-24 + 1e-6.
// Backward: a pixel gathers one term per tap reaching it (`terms`, the longest gather list),
// each off by the same weight error times |g| <= 1: atol terms * 2 * size * 2^-24 + 1e-5,
// rtol 1e-5.
TEST_P(SampleTest, ForwardAndBackwardMatchDoubleReference) {
  Context& ctx = testing::device();
  const SampleCase p = GetParam();
  const reference::SampleDims d{p.batch, p.channels, p.height, p.width, p.rays};
  const auto fv = testing::random_vector(static_cast<std::size_t>(p.batch) * p.channels * p.height * p.width, 121);
  const auto cv = ray_coords(p.batch, p.rays, 122);
  const auto gv = testing::random_vector(static_cast<std::size_t>(p.batch) * p.rays * p.channels, 123);
  const double pos = 2.0 * std::max(p.height, p.width) * std::ldexp(1.0, -24);

  Tensor features = Tensor::from_host(ctx, {p.batch, p.channels, p.height, p.width}, fv);
  Tensor coords = Tensor::from_host(ctx, {p.batch, p.rays, 2}, cv);
  Tensor out = Tensor::empty(ctx, {p.batch * p.rays, p.channels});
  grid_sample_forward(ctx, features, coords, out);
  EXPECT_TRUE(testing::all_close(out.to_host(ctx),
                                 reference::grid_sample_forward(reference::to_double(fv), reference::to_double(cv), d),
                                 2 * pos + 1e-6, 0));

  // The fused sample + L2 normalisation against the two references composed. A normalised
  // value errs by the sample's error over the row norm (at least ~sqrt(channels / 3) / 2 here).
  Tensor normalized = Tensor::empty(ctx, {p.batch * p.rays, p.channels});
  grid_sample_normalized_forward(ctx, features, coords, normalized);
  const auto sampled = reference::grid_sample_forward(reference::to_double(fv), reference::to_double(cv), d);
  EXPECT_TRUE(testing::all_close(
      normalized.to_host(ctx), reference::l2_normalize_forward(sampled, p.batch * p.rays, p.channels, 1e-12),
      4 * pos + 2e-6, 1e-6));

  const GridSampleIndex index = grid_sample_index(ctx, cv, p.batch, p.rays, p.height, p.width);
  Tensor dout = Tensor::from_host(ctx, {p.batch * p.rays, p.channels}, gv);
  Tensor df = Tensor::empty(ctx, {p.batch, p.channels, p.height, p.width});
  grid_sample_backward(ctx, index, dout, df);
  const auto first = df.to_host(ctx);
  const auto start = ctx.download(index.pixel_start);
  int terms = 0;
  for (std::size_t q = 0; q + 1 < start.size(); ++q) terms = std::max(terms, start[q + 1] - start[q]);
  EXPECT_TRUE(testing::all_close(first,
                                 reference::grid_sample_backward(reference::to_double(gv), reference::to_double(cv), d),
                                 terms * pos + 1e-5, 1e-5));
  for (int run = 0; run < 2; ++run) {
    grid_sample_backward(ctx, index, dout, df);
    EXPECT_EQ(df.to_host(ctx), first) << "backward is not deterministic";
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, SampleTest,
                         ::testing::Values(SampleCase{1, 1, 1, 1, 33},  // a single pixel
                                           SampleCase{1, 7, 7, 13, 33}, SampleCase{3, 33, 13, 7, 257},
                                           SampleCase{2, 1, 2, 2, 20},  // rays far outnumber pixels
                                           SampleCase{2, 64, 112, 112, 1024}),
                         [](const ::testing::TestParamInfo<SampleCase>& param_info) {
                           const SampleCase& p = param_info.param;
                           return std::to_string(p.batch) + "x" + std::to_string(p.channels) + "_" +
                                  std::to_string(p.height) + "x" + std::to_string(p.width) + "_" +
                                  std::to_string(p.rays) + "rays";
                         });

// The reference backward is the gradient of <forward(features), g> (linear, so central
// differences are exact up to rounding: 1e-8).
TEST(Sample, ReferenceBackwardMatchesFiniteDifferences) {
  const reference::SampleDims d{2, 3, 4, 5, 12};
  const auto coords = reference::to_double(ray_coords(d.batch, d.rays, 131));
  const auto f = reference::to_double(testing::random_vector(2 * 3 * 4 * 5, 132));
  const auto g = reference::to_double(testing::random_vector(2 * 12 * 3, 133));
  const auto fd = reference::numeric_gradient(
      [&](const std::vector<double>& fs) { return reference::dot(reference::grid_sample_forward(fs, coords, d), g); },
      f);
  const auto want = reference::grid_sample_backward(g, coords, d);
  for (std::size_t i = 0; i < f.size(); ++i) EXPECT_NEAR(fd[i], want[i], 1e-8) << i;
}

// The host-built gather lists carry bitwise the forward's weights: with channel k of the map
// one-hot at pixel k, forward row r holds ray r's weights; with dout = 1 for that one ray, the
// backward hands back the same weights at the same pixels.
TEST(Sample, BackwardWeightsAreBitwiseTheForwardWeights) {
  Context& ctx = testing::device();
  const int h = 4, w = 5, pixels = h * w;
  const auto cv = ray_coords(1, 10, 141);  // the pinned border cases
  std::vector<float> one_hot(static_cast<std::size_t>(pixels) * pixels, 0.0f);
  for (int k = 0; k < pixels; ++k) one_hot[static_cast<std::size_t>(k) * pixels + k] = 1.0f;
  Tensor features = Tensor::from_host(ctx, {1, pixels, h, w}, one_hot);
  for (int r = 0; r < 10; ++r) {
    const std::vector<float> uv{cv[2 * r], cv[2 * r + 1]};
    Tensor coords = Tensor::from_host(ctx, {1, 1, 2}, uv);
    Tensor out = Tensor::empty(ctx, {1, pixels});
    grid_sample_forward(ctx, features, coords, out);
    Tensor dout = Tensor::from_host(ctx, {1, 1}, {1.0f});
    Tensor df = Tensor::empty(ctx, {1, 1, h, w});
    grid_sample_backward(ctx, grid_sample_index(ctx, uv, 1, 1, h, w), dout, df);
    EXPECT_EQ(df.to_host(ctx), out.to_host(ctx)) << "ray " << r << " at (" << uv[0] << ", " << uv[1] << ")";
  }
}

TEST(Sample, RejectsBadShapesAndCoordinates) {
  Context& ctx = testing::device();
  Tensor features = Tensor::zeros(ctx, {2, 3, 4, 5}), coords = Tensor::zeros(ctx, {2, 6, 2});
  Tensor out = Tensor::zeros(ctx, {12, 3}), out_wide = Tensor::zeros(ctx, {12, 4});
  Tensor out_no_channels = Tensor::zeros(ctx, {12, 0}), out_no_rays = Tensor::zeros(ctx, {0, 3});
  EXPECT_THROW(grid_sample_forward(ctx, features, Tensor::zeros(ctx, {1, 6, 2}), out), Error);  // batch
  EXPECT_THROW(grid_sample_forward(ctx, features, Tensor::zeros(ctx, {2, 6, 3}), out), Error);  // not (u, v)
  EXPECT_THROW(grid_sample_forward(ctx, features, coords, out_wide), Error);
  EXPECT_THROW(grid_sample_forward(ctx, features.view({6, 4, 5}), coords, out), Error);
  EXPECT_THROW(grid_sample_forward(ctx, Tensor::zeros(ctx, {2, 0, 4, 5}), coords, out_no_channels), Error);
  EXPECT_THROW(grid_sample_forward(ctx, features, Tensor::zeros(ctx, {2, 0, 2}), out_no_rays), Error);

  std::vector<float> cv(24, 0.5f);
  EXPECT_THROW(grid_sample_index(ctx, cv, 2, 5, 4, 5), Error);  // 24 values for 10 rays
  EXPECT_THROW(grid_sample_index(ctx, cv, 2, 6, 0, 5), Error);
  cv[7] = NAN;
  EXPECT_THROW(grid_sample_index(ctx, cv, 2, 6, 4, 5), Error);
  cv[7] = 0.5f;
  const GridSampleIndex index = grid_sample_index(ctx, cv, 2, 6, 4, 5);
  Tensor df = Tensor::zeros(ctx, {2, 3, 4, 5}), df_transposed = Tensor::zeros(ctx, {2, 3, 5, 4});
  EXPECT_THROW(grid_sample_backward(ctx, index, Tensor::zeros(ctx, {10, 3}), df), Error);
  EXPECT_THROW(grid_sample_backward(ctx, index, out, df_transposed), Error);
  EXPECT_THROW(grid_sample_backward(ctx, GridSampleIndex{}, out, df), Error);
}

}  // namespace rayonet

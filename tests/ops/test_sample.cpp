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

// The fused sample + L2 normalisation + concatenation after (u, v) + ReLU against the double
// references composed. Sampled values: fp32 positions are off by up to ~2 * size * 2^-24
// pixels, which moves a weight by as much, and values in [-1, 1] differ by up to 2 between
// neighbours; a normalised value errs by that over the row norm (at least ~sqrt(channels / 3)
// / 2 here): atol 4 * size * 2^-24 + 2e-6. The coordinates are copied exactly.
TEST_P(SampleTest, DecoderInputMatchesDoubleReference) {
  Context& ctx = testing::device();
  const SampleCase p = GetParam();
  const reference::SampleDims d{p.batch, p.channels, p.height, p.width, p.rays};
  const auto fv = testing::random_vector(static_cast<std::size_t>(p.batch) * p.channels * p.height * p.width, 121);
  const auto cv = ray_coords(p.batch, p.rays, 122);
  const double pos = 2.0 * std::max(p.height, p.width) * std::ldexp(1.0, -24);

  // The reference reads NCHW, the kernel channels last.
  Tensor features = Tensor::from_host(ctx, {p.batch, p.height, p.width, p.channels},
                                      testing::channels_last(fv, p.batch, p.channels, p.height, p.width));
  Tensor coords = Tensor::from_host(ctx, {p.batch, p.rays, 2}, cv);
  const std::int64_t rays = static_cast<std::int64_t>(p.batch) * p.rays, cols = p.channels + 2;
  Tensor x0 = Tensor::empty(ctx, {rays, cols}), relu_x0 = Tensor::empty(ctx, {rays, cols});
  sample_decoder_input(ctx, features, coords, x0, relu_x0);
  const auto sampled = reference::grid_sample_forward(reference::to_double(fv), reference::to_double(cv), d);
  const auto normalized = reference::l2_normalize_forward(sampled, rays, p.channels, 1e-12);
  std::vector<double> want(static_cast<std::size_t>(rays * cols)), want_relu(want.size());
  for (std::int64_t r = 0; r < rays; ++r)
    for (std::int64_t j = 0; j < cols; ++j) {
      const std::size_t at = static_cast<std::size_t>(r * cols + j);
      want[at] = j < 2 ? cv[static_cast<std::size_t>(2 * r + j)] : normalized[static_cast<std::size_t>(r * p.channels + j - 2)];
      want_relu[at] = std::max(0.0, want[at]);
    }
  EXPECT_TRUE(testing::all_close(x0.to_host(ctx), want, 4 * pos + 2e-6, 1e-6));
  EXPECT_TRUE(testing::all_close(relu_x0.to_host(ctx), want_relu, 4 * pos + 2e-6, 1e-6));
}

INSTANTIATE_TEST_SUITE_P(Sizes, SampleTest,
                         ::testing::Values(SampleCase{1, 1, 1, 1, 33},  // a single pixel
                                           SampleCase{1, 7, 7, 13, 33}, SampleCase{3, 33, 13, 7, 257},
                                           SampleCase{2, 1, 2, 2, 20},  // rays far outnumber pixels
                                           SampleCase{1, 256, 112, 112, 4096}),  // reconstruction's C_p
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

TEST(Sample, RejectsBadShapes) {
  Context& ctx = testing::device();
  Tensor features = Tensor::zeros(ctx, {2, 4, 5, 3}), coords = Tensor::zeros(ctx, {2, 6, 2});
  Tensor out = Tensor::zeros(ctx, {12, 5}), out_wide = Tensor::zeros(ctx, {12, 6});
  Tensor out_no_channels = Tensor::zeros(ctx, {12, 2}), out_no_rays = Tensor::zeros(ctx, {0, 5});
  const auto sample = [&](const Tensor& f, const Tensor& c, Tensor& o) {
    Tensor relu = Tensor::zeros(ctx, o.shape());
    sample_decoder_input(ctx, f, c, o, relu);
  };
  EXPECT_THROW(sample(features, Tensor::zeros(ctx, {1, 6, 2}), out), Error);  // batch
  EXPECT_THROW(sample(features, Tensor::zeros(ctx, {2, 6, 3}), out), Error);  // not (u, v)
  EXPECT_THROW(sample(features, coords, out_wide), Error);
  EXPECT_THROW(sample(features.view({8, 5, 3}), coords, out), Error);
  EXPECT_THROW(sample(Tensor::zeros(ctx, {2, 4, 5, 0}), coords, out_no_channels), Error);
  EXPECT_THROW(sample(features, Tensor::zeros(ctx, {2, 0, 2}), out_no_rays), Error);
  Tensor relu_wide = Tensor::zeros(ctx, {12, 6});
  EXPECT_THROW(sample_decoder_input(ctx, features, coords, out, relu_wide), Error);  // the two outputs differ
}

}  // namespace rayonet

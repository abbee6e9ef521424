#include <algorithm>
#include <cmath>

#include "core/ops/sparse_sample.hpp"
#include "tests/reference/numeric_grad.hpp"
#include "tests/reference/sample.hpp"
#include "tests/reference/upsample.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

// Random (u, v) in [-0.05, 1.05]^2 with corners, edges and a cluster of identical rays.
std::vector<float> ray_coords(int batch, int rays, std::uint32_t seed) {
  std::vector<float> c = testing::random_vector(static_cast<std::size_t>(batch) * rays * 2, seed, -0.05f, 1.05f);
  const float pinned[][2] = {{0, 0}, {1, 1}, {0, 1}, {1, 0}, {0.5f, 0.5f}, {-0.01f, 0.3f}, {1.02f, -0.2f}};
  for (int b = 0; b < batch; ++b)
    for (int t = 0; t < std::min(rays, 12); ++t) {
      float* uv = &c[2 * (static_cast<std::size_t>(b) * rays + t)];
      uv[0] = t < 7 ? pinned[t][0] : 0.3f;
      uv[1] = t < 7 ? pinned[t][1] : 0.6f;
    }
  return c;
}

}  // namespace

struct SparseSampleCase {
  int batch, channels, h, w, up_h, up_w, rays;
};

class SparseSampleTest : public ::testing::TestWithParam<SparseSampleCase> {};

// Against the two reference steps in double: upsample to (up_h, up_w), then grid-sample. The
// fp32 weights are rounded once from double (relative 2^-24 each, up to 16 of them per ray);
// backward sums up to (rays reaching a pixel) such terms.
TEST_P(SparseSampleTest, MatchesUpsampleThenSampleInDouble) {
  Context& ctx = testing::device();
  const SparseSampleCase p = GetParam();
  const auto fv = testing::random_vector(static_cast<std::size_t>(p.batch) * p.channels * p.h * p.w, 31);
  const auto cv = ray_coords(p.batch, p.rays, 32);
  const auto gv = testing::random_vector(static_cast<std::size_t>(p.batch) * p.rays * p.channels, 33);
  const int planes = p.batch * p.channels;
  const reference::SampleDims d{p.batch, p.channels, p.up_h, p.up_w, p.rays};

  const auto up = reference::upsample_bilinear_forward(reference::to_double(fv), planes, p.h, p.w, p.up_h, p.up_w);
  const auto want = reference::grid_sample_forward(up, reference::to_double(cv), d);
  const SparseSampleIndex index = sparse_sample_index(ctx, cv, p.batch, p.rays, p.h, p.w, p.up_h, p.up_w);
  Tensor features = Tensor::from_host(ctx, {p.batch, p.channels, p.h, p.w}, fv);
  // Written into columns [3, 3 + Ch) of a wider row tensor, the others untouched.
  const std::int64_t width = p.channels + 5;
  Tensor out = Tensor::from_host(ctx, {p.batch * p.rays, width},
                                 std::vector<float>(static_cast<std::size_t>(p.batch * p.rays * width), 7.0f));
  sparse_sample_forward(ctx, index, features, out, 3);
  const auto got = out.to_host(ctx);
  std::vector<float> cols;
  for (std::int64_t r = 0; r < p.batch * p.rays; ++r)
    for (std::int64_t c = 0; c < width; ++c) {
      const float v = got[static_cast<std::size_t>(r * width + c)];
      if (c >= 3 && c < 3 + p.channels)
        cols.push_back(v);
      else
        ASSERT_EQ(v, 7.0f) << "column " << c << " outside the written range changed";
    }
  EXPECT_TRUE(testing::all_close(cols, want, 1e-5, 1e-5));

  // Backward: the adjoint of the same two steps.
  const auto dup = reference::grid_sample_backward(reference::to_double(gv), reference::to_double(cv), d);
  const auto dwant = reference::upsample_bilinear_backward(dup, planes, p.h, p.w, p.up_h, p.up_w);
  std::vector<float> wide(static_cast<std::size_t>(p.batch * p.rays * width), 100.0f);
  for (std::int64_t r = 0; r < p.batch * p.rays; ++r)
    for (int c = 0; c < p.channels; ++c)
      wide[static_cast<std::size_t>(r * width + 3 + c)] = gv[static_cast<std::size_t>(r * p.channels + c)];
  Tensor dout = Tensor::from_host(ctx, {p.batch * p.rays, width}, wide);
  Tensor df = Tensor::from_host(ctx, {p.batch, p.channels, p.h, p.w},
                                std::vector<float>(static_cast<std::size_t>(planes) * p.h * p.w, NAN));
  sparse_sample_backward(ctx, index, dout, df, 3);
  const auto first = df.to_host(ctx);
  EXPECT_TRUE(testing::all_close(first, dwant, 1e-5 * p.rays, 1e-5));
  sparse_sample_backward(ctx, index, dout, df, 3);
  EXPECT_EQ(df.to_host(ctx), first) << "backward is not deterministic";
}

INSTANTIATE_TEST_SUITE_P(Sizes, SparseSampleTest,
                         ::testing::Values(SparseSampleCase{2, 3, 7, 5, 29, 31, 37},    // awkward sizes
                                           SparseSampleCase{1, 65, 14, 14, 112, 112, 50},  // layer3 at 112
                                           SparseSampleCase{3, 2, 9, 6, 9, 6, 20},    // no upsampling
                                           SparseSampleCase{1, 1, 1, 1, 8, 8, 5},      // a single pixel
                                           SparseSampleCase{2, 4, 2, 3, 5, 7, 64}),
                         [](const auto& param_info) {
                           const SparseSampleCase& p = param_info.param;
                           return std::to_string(p.batch) + "x" + std::to_string(p.channels) + "_" +
                                  std::to_string(p.h) + "x" + std::to_string(p.w) + "_up" + std::to_string(p.up_h) +
                                  "x" + std::to_string(p.up_w) + "_T" + std::to_string(p.rays);
                         });

TEST(SparseSample, BadShapesAreErrors) {
  Context& ctx = testing::device();
  const std::vector<float> coords = {0.5f, 0.5f, 0.1f, 0.9f};
  EXPECT_THROW(sparse_sample_index(ctx, coords, 1, 3, 4, 4, 8, 8), Error);  // 2 rays given
  EXPECT_THROW(sparse_sample_index(ctx, coords, 1, 2, 4, 4, 2, 8), Error);  // upsampled smaller
  EXPECT_THROW(sparse_sample_index(ctx, {0.5f, NAN, 0.1f, 0.9f}, 1, 2, 4, 4, 8, 8), Error);
  const SparseSampleIndex index = sparse_sample_index(ctx, coords, 1, 2, 4, 4, 8, 8);
  Tensor f = Tensor::zeros(ctx, {1, 3, 4, 4}), out = Tensor::zeros(ctx, {2, 4});
  EXPECT_THROW(sparse_sample_forward(ctx, index, f, out, 2), Error);  // columns 2..5 do not fit
  Tensor wrong = Tensor::zeros(ctx, {1, 3, 5, 4});
  EXPECT_THROW(sparse_sample_forward(ctx, index, wrong, out, 0), Error);
  EXPECT_THROW(sparse_sample_backward(ctx, index, out, wrong, 0), Error);
}

}  // namespace rayonet

#include <algorithm>
#include <cmath>

#include "core/ops/upsample.hpp"
#include "tests/reference/numeric_grad.hpp"
#include "tests/reference/upsample.hpp"
#include "tests/testing.hpp"

namespace rayonet {

struct UpsampleCase {
  int n, c, h, w, out_h, out_w;
};

class UpsampleTest : public ::testing::TestWithParam<UpsampleCase> {};

// The fp32 source position o * scale (scale rounded in fp32, as PyTorch does) is off by up to
// pos = 2 * in * 2^-24, which moves a weight by pos; values in [-1, 1] differ by up to 2
// between neighbours, so atol 2 * pos plus the rounding of the sum onto the base map.
TEST_P(UpsampleTest, AccumulateMatchesDoubleReference) {
  Context& ctx = testing::device();
  const UpsampleCase p = GetParam();
  const int planes = p.n * p.c;
  const double pos = 2.0 * std::max(p.h, p.w) * std::ldexp(1.0, -24);
  const auto xv = testing::random_vector(static_cast<std::size_t>(planes) * p.h * p.w, 101);
  const auto base = testing::random_vector(static_cast<std::size_t>(planes) * p.out_h * p.out_w, 103);
  // The reference resizes NCHW planes; the kernel reads and writes channels last.
  Tensor x = Tensor::from_host(ctx, {p.n, p.h, p.w, p.c}, testing::channels_last(xv, p.n, p.c, p.h, p.w));
  Tensor acc =
      Tensor::from_host(ctx, {p.n, p.out_h, p.out_w, p.c}, testing::channels_last(base, p.n, p.c, p.out_h, p.out_w));
  upsample_bilinear_accumulate(ctx, {x}, acc);
  std::vector<double> want =
      reference::upsample_bilinear_forward(reference::to_double(xv), planes, p.h, p.w, p.out_h, p.out_w);
  for (std::size_t i = 0; i < want.size(); ++i) want[i] += base[i];
  EXPECT_TRUE(
      testing::all_close(acc.to_host(ctx), testing::channels_last(want, p.n, p.c, p.out_h, p.out_w), 2 * pos + 2e-6, 0));
}

INSTANTIATE_TEST_SUITE_P(Sizes, UpsampleTest,
                         ::testing::Values(UpsampleCase{2, 3, 56, 56, 112, 112}, UpsampleCase{1, 2, 28, 28, 112, 112},
                                           UpsampleCase{3, 1, 14, 14, 112, 112}, UpsampleCase{1, 3, 7, 13, 33, 17},
                                           UpsampleCase{2, 1, 7, 13, 7, 13},  // same size: the identity
                                           UpsampleCase{1, 2, 13, 7, 5, 3},   // downsampling
                                           UpsampleCase{2, 19, 7, 5, 12, 9},  // channels: 2 vectors and 3 lanes
                                           UpsampleCase{1, 1, 1, 1, 4, 3},    // one input pixel
                                           UpsampleCase{1, 2, 5, 4, 1, 1}),   // one output pixel: reads the corner
                         [](const ::testing::TestParamInfo<UpsampleCase>& param_info) {
                           const UpsampleCase& p = param_info.param;
                           return std::to_string(p.n) + "x" + std::to_string(p.c) + "_" + std::to_string(p.h) + "x" +
                                  std::to_string(p.w) + "_to_" + std::to_string(p.out_h) + "x" +
                                  std::to_string(p.out_w);
                         });

// The reference backward (tests/ops/test_sparse_sample composes it) is the gradient of
// <forward(x), g> (linear in x, so central differences are exact up to rounding: 1e-8).
TEST(Upsample, ReferenceBackwardMatchesFiniteDifferences) {
  const int planes = 2, h = 3, w = 4, out_h = 7, out_w = 5;
  const auto x = reference::to_double(testing::random_vector(planes * h * w, 111));
  const auto g = reference::to_double(testing::random_vector(planes * out_h * out_w, 112));
  const auto fd = reference::numeric_gradient(
      [&](const std::vector<double>& xs) {
        return reference::dot(reference::upsample_bilinear_forward(xs, planes, h, w, out_h, out_w), g);
      },
      x);
  const auto want = reference::upsample_bilinear_backward(g, planes, h, w, out_h, out_w);
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(fd[i], want[i], 1e-8) << i;
}

namespace {

// Three maps of the given sizes summed into one [n, oh, ow, c] in a single pass, against the
// reference upsampling of each; each source errs by up to 2 * pos (as in
// AccumulateMatchesDoubleReference). Returns the sources.
std::vector<Tensor> check_three_maps(int n, int c, int oh, int ow, const int (&sizes)[3][2]) {
  Context& ctx = testing::device();
  const int planes = n * c;
  const auto base = testing::random_vector(static_cast<std::size_t>(planes) * oh * ow, 140);
  std::vector<double> want(base.begin(), base.end());
  std::vector<Tensor> xs;
  double atol = 2e-6;
  for (int i = 0; i < 3; ++i) {
    atol += 4.0 * std::max(sizes[i][0], sizes[i][1]) * std::ldexp(1.0, -24);
    const auto xv = testing::random_vector(static_cast<std::size_t>(planes) * sizes[i][0] * sizes[i][1], 141 + i);
    xs.push_back(Tensor::from_host(ctx, {n, sizes[i][0], sizes[i][1], c},
                                   testing::channels_last(xv, n, c, sizes[i][0], sizes[i][1])));
    const auto up =
        reference::upsample_bilinear_forward(reference::to_double(xv), planes, sizes[i][0], sizes[i][1], oh, ow);
    for (std::size_t j = 0; j < want.size(); ++j) want[j] += up[j];
  }
  Tensor y = Tensor::from_host(ctx, {n, oh, ow, c}, testing::channels_last(base, n, c, oh, ow));
  upsample_bilinear_accumulate(ctx, xs, y);
  EXPECT_TRUE(testing::all_close(y.to_host(ctx), testing::channels_last(want, n, c, oh, ow), atol, 0));
  return xs;
}

}  // namespace

TEST(Upsample, AccumulatesThreeMapsOfDifferentSizes) {
  Context& ctx = testing::device();
  const int sizes[3][2] = {{15, 9}, {8, 5}, {4, 3}};
  const std::vector<Tensor> xs = check_three_maps(2, 3, 29, 17, sizes);
  Tensor y = Tensor::empty(ctx, {2, 29, 17, 3}), wrong = Tensor::empty(ctx, {2, 3, 3, 4});
  EXPECT_THROW(upsample_bilinear_accumulate(ctx, {xs[0], wrong}, y), Error);
  EXPECT_THROW(upsample_bilinear_accumulate(ctx, {xs[0], xs[1], xs[2], xs[0]}, y), Error);
}

// The encoder's full local map at 224 px: layer1..3 projected to 256 channels at 56, 28 and
// 14, summed at 112.
TEST(Upsample, AccumulatesTheEncoderLocalMap) {
  const int sizes[3][2] = {{56, 56}, {28, 28}, {14, 14}};
  check_three_maps(1, 256, 112, 112, sizes);
}

TEST(Upsample, RejectsBadShapes) {
  Context& ctx = testing::device();
  Tensor x = Tensor::zeros(ctx, {2, 7, 7, 3}), y = Tensor::zeros(ctx, {2, 14, 14, 3});
  Tensor other_c = Tensor::zeros(ctx, {2, 14, 14, 4}), other_n = Tensor::zeros(ctx, {1, 14, 14, 3});
  Tensor flat = Tensor::zeros(ctx, {6, 49}), e = Tensor::zeros(ctx, {2, 0, 14, 3});
  EXPECT_THROW(upsample_bilinear_accumulate(ctx, {x}, other_c), Error);
  EXPECT_THROW(upsample_bilinear_accumulate(ctx, {x}, other_n), Error);
  EXPECT_THROW(upsample_bilinear_accumulate(ctx, {flat}, y), Error);
  EXPECT_THROW(upsample_bilinear_accumulate(ctx, {x}, e), Error);
  EXPECT_THROW(upsample_bilinear_accumulate(ctx, {}, y), Error);
}

}  // namespace rayonet

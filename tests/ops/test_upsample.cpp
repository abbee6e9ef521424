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
// pos = 2 * in * 2^-24, which moves a weight by pos. Forward: values in [-1, 1] differ by up
// to 2 between neighbours, so atol 2 * pos + 1e-6. Backward: each input gathers at most
// (2 * out / in + 2)^2 terms per axis pair with |g| <= 1, each weight off by <= pos (plus
// fp32 rounding of the sum): atol terms * pos + 1e-5.
TEST_P(UpsampleTest, ForwardAndBackwardMatchDoubleReference) {
  Context& ctx = testing::device();
  const UpsampleCase p = GetParam();
  const int planes = p.n * p.c;
  const double pos = 2.0 * std::max(p.h, p.w) * std::ldexp(1.0, -24);
  const double terms = (2.0 * p.out_h / p.h + 2) * (2.0 * p.out_w / p.w + 2);
  const auto xv = testing::random_vector(static_cast<std::size_t>(planes) * p.h * p.w, 101);
  const auto gv = testing::random_vector(static_cast<std::size_t>(planes) * p.out_h * p.out_w, 102);
  Tensor x = Tensor::from_host(ctx, {p.n, p.c, p.h, p.w}, xv);
  Tensor y = Tensor::empty(ctx, {p.n, p.c, p.out_h, p.out_w});
  upsample_bilinear_forward(ctx, x, y);
  EXPECT_TRUE(testing::all_close(
      y.to_host(ctx),
      reference::upsample_bilinear_forward(reference::to_double(xv), planes, p.h, p.w, p.out_h, p.out_w),
      2 * pos + 1e-6, 0));

  // Accumulating onto a map that holds values already adds exactly that map.
  const auto base = testing::random_vector(static_cast<std::size_t>(planes) * p.out_h * p.out_w, 103);
  Tensor acc = Tensor::from_host(ctx, y.shape(), base);
  upsample_bilinear_accumulate(ctx, {x}, acc);
  std::vector<double> want_acc =
      reference::upsample_bilinear_forward(reference::to_double(xv), planes, p.h, p.w, p.out_h, p.out_w);
  for (std::size_t i = 0; i < want_acc.size(); ++i) want_acc[i] += base[i];
  EXPECT_TRUE(testing::all_close(acc.to_host(ctx), want_acc, 2 * pos + 2e-6, 0));

  Tensor g = Tensor::from_host(ctx, {p.n, p.c, p.out_h, p.out_w}, gv);
  Tensor dx = Tensor::empty(ctx, {p.n, p.c, p.h, p.w});
  upsample_bilinear_backward(ctx, g, dx);
  const auto first = dx.to_host(ctx);
  EXPECT_TRUE(testing::all_close(
      first, reference::upsample_bilinear_backward(reference::to_double(gv), planes, p.h, p.w, p.out_h, p.out_w),
      terms * pos + 1e-5, 0));
  upsample_bilinear_backward(ctx, g, dx);
  EXPECT_EQ(dx.to_host(ctx), first) << "backward is not deterministic";
}

INSTANTIATE_TEST_SUITE_P(Sizes, UpsampleTest,
                         ::testing::Values(UpsampleCase{2, 3, 56, 56, 112, 112}, UpsampleCase{1, 2, 28, 28, 112, 112},
                                           UpsampleCase{3, 1, 14, 14, 112, 112}, UpsampleCase{1, 3, 7, 13, 33, 17},
                                           UpsampleCase{2, 1, 7, 13, 7, 13},  // same size: the identity
                                           UpsampleCase{1, 2, 13, 7, 5, 3},   // downsampling
                                           UpsampleCase{1, 1, 1, 1, 4, 3},    // one input pixel
                                           UpsampleCase{1, 2, 5, 4, 1, 1}),   // one output pixel: reads the corner
                         [](const ::testing::TestParamInfo<UpsampleCase>& param_info) {
                           const UpsampleCase& p = param_info.param;
                           return std::to_string(p.n) + "x" + std::to_string(p.c) + "_" + std::to_string(p.h) + "x" +
                                  std::to_string(p.w) + "_to_" + std::to_string(p.out_h) + "x" +
                                  std::to_string(p.out_w);
                         });

// The reference backward is the gradient of <forward(x), g> (linear in x, so central
// differences are exact up to rounding: 1e-8).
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

// Three maps of different sizes summed into one in a single pass, against the reference
// upsampling of each.
TEST(Upsample, AccumulatesThreeMapsOfDifferentSizes) {
  Context& ctx = testing::device();
  const int planes = 2 * 3, oh = 29, ow = 17;
  const int sizes[3][2] = {{15, 9}, {8, 5}, {4, 3}};
  const auto base = testing::random_vector(static_cast<std::size_t>(planes) * oh * ow, 140);
  std::vector<double> want(base.begin(), base.end());
  std::vector<Tensor> xs;
  for (int i = 0; i < 3; ++i) {
    const auto xv = testing::random_vector(static_cast<std::size_t>(planes) * sizes[i][0] * sizes[i][1], 141 + i);
    xs.push_back(Tensor::from_host(ctx, {2, 3, sizes[i][0], sizes[i][1]}, xv));
    const auto up = reference::upsample_bilinear_forward(reference::to_double(xv), planes, sizes[i][0], sizes[i][1], oh, ow);
    for (std::size_t j = 0; j < want.size(); ++j) want[j] += up[j];
  }
  Tensor y = Tensor::from_host(ctx, {2, 3, oh, ow}, base);
  upsample_bilinear_accumulate(ctx, xs, y);
  EXPECT_TRUE(testing::all_close(y.to_host(ctx), want, 1e-5, 0));
  Tensor wrong = Tensor::empty(ctx, {2, 4, 3, 3});
  EXPECT_THROW(upsample_bilinear_accumulate(ctx, {xs[0], wrong}, y), Error);
  EXPECT_THROW(upsample_bilinear_accumulate(ctx, {xs[0], xs[1], xs[2], xs[0]}, y), Error);
}

TEST(Upsample, RejectsBadShapes) {
  Context& ctx = testing::device();
  Tensor x = Tensor::zeros(ctx, {2, 3, 7, 7}), y = Tensor::zeros(ctx, {2, 3, 14, 14});
  Tensor other_c = Tensor::zeros(ctx, {2, 4, 14, 14}), other_n = Tensor::zeros(ctx, {1, 3, 14, 14});
  Tensor flat = Tensor::zeros(ctx, {6, 49}), e = Tensor::zeros(ctx, {2, 3, 0, 14});
  EXPECT_THROW(upsample_bilinear_forward(ctx, x, other_c), Error);
  EXPECT_THROW(upsample_bilinear_forward(ctx, x, other_n), Error);
  EXPECT_THROW(upsample_bilinear_forward(ctx, flat, y), Error);
  EXPECT_THROW(upsample_bilinear_forward(ctx, x, e), Error);
  EXPECT_THROW(upsample_bilinear_backward(ctx, other_c, x), Error);
  EXPECT_THROW(upsample_bilinear_backward(ctx, e, x), Error);
}

}  // namespace rayonet

#include <cstring>

#include "core/ops/loss.hpp"
#include "tests/reference/loss.hpp"
#include "tests/reference/numeric_grad.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

// 0/1 targets from a fixed seed.
std::vector<float> occupancy(std::size_t n, std::uint32_t seed) {
  std::vector<float> v = testing::random_vector(n, seed, 0.0f, 1.0f);
  for (float& t : v) t = t < 0.4f ? 1.0f : 0.0f;
  return v;
}

// Logits in [-6, 6], with every 17th one pushed to +-80: exp(80) overflows fp32, so these
// check the stable forms in the loss and the sigmoid.
std::vector<float> logits_with_extremes(std::size_t n, std::uint32_t seed) {
  std::vector<float> v = testing::random_vector(n, seed, -6.0f, 6.0f);
  for (std::size_t i = 0; i < n; i += 17) v[i] = v[i] < 0 ? -80.0f : 80.0f;
  return v;
}

float loss_on_device(Context& ctx, const Tensor& logits, const Tensor& targets) {
  Tensor loss = Tensor::empty(ctx, {1});
  bce_with_logits_forward(ctx, logits, targets, loss);
  return loss.to_host(ctx)[0];
}

}  // namespace

struct LossCase {
  int rows, cols;
};

class LossTest : public ::testing::TestWithParam<LossCase> {};

// Forward: each row is a fp32 sum of `cols` terms (16 interleaved partial sums, then a tail)
// and the rows are folded by a tree, so the relative error stays below ~cols * 2^-24 ~ 1e-5
// for cols = 128.
// Backward: a few roundings per element, rtol 1e-5 plus atol 1e-7 / rows for the terms that
// cancel to ~0 (sigmoid ~ y).
TEST_P(LossTest, MatchesDoubleReference) {
  Context& ctx = testing::device();
  const LossCase p = GetParam();
  const std::size_t n = static_cast<std::size_t>(p.rows) * p.cols;
  const auto xv = logits_with_extremes(n, 41), yv = occupancy(n, 42);
  const auto xd = reference::to_double(xv), yd = reference::to_double(yv);
  Tensor x = Tensor::from_host(ctx, {p.rows, p.cols}, xv), y = Tensor::from_host(ctx, {p.rows, p.cols}, yv);

  const double want = reference::bce_with_logits(xd, yd, p.rows);
  EXPECT_NEAR(loss_on_device(ctx, x, y), want, 1e-5 * std::fabs(want) + 1e-6);

  Tensor dx = Tensor::empty(ctx, {p.rows, p.cols});
  bce_with_logits_backward(ctx, x, y, 0.5f, dx);
  EXPECT_TRUE(testing::all_close(dx.to_host(ctx), reference::bce_with_logits_backward(xd, yd, p.rows, 0.5),
                                 1e-7 / p.rows, 1e-5));

  for (const float t : {0.2f, 0.5f}) {
    const IouCounts got = ray_iou(ctx, x, y, t);
    const auto [inter, uni] = reference::iou_counts(xd, yd, t);
    EXPECT_EQ(got.intersection, inter) << "threshold " << t;
    EXPECT_EQ(got.union_count, uni) << "threshold " << t;
  }
}

INSTANTIATE_TEST_SUITE_P(AwkwardSizes, LossTest,
                         ::testing::Values(LossCase{1, 1}, LossCase{7, 128}, LossCase{33, 7}, LossCase{5, 37}, LossCase{257, 128},
                                           LossCase{3 * 1024 + 5, 128}),
                         [](const ::testing::TestParamInfo<LossCase>& param_info) {
                           return std::to_string(param_info.param.rows) + "x" + std::to_string(param_info.param.cols);
                         });

// The reference backward is the gradient of the reference loss (times the upstream scale):
// central differences in double agree to 1e-8.
TEST(Loss, ReferenceBackwardMatchesFiniteDifferences) {
  const int rows = 3, cols = 11;
  const auto x = reference::to_double(testing::random_vector(rows * cols, 51, -4.0f, 4.0f));
  const auto y = reference::to_double(occupancy(rows * cols, 52));
  const auto fd = reference::numeric_gradient(
      [&](const std::vector<double>& xs) { return 2.0 * reference::bce_with_logits(xs, y, rows); }, x);
  const auto want = reference::bce_with_logits_backward(x, y, rows, 2.0);
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(fd[i], want[i], 1e-8) << i;
}

TEST(Loss, RepeatedRunsAreBitwiseIdentical) {
  Context& ctx = testing::device();
  const int rows = 2048 + 3, cols = 128;
  Tensor x = Tensor::from_host(ctx, {rows, cols}, logits_with_extremes(rows * cols, 61));
  Tensor y = Tensor::from_host(ctx, {rows, cols}, occupancy(rows * cols, 62));
  const float first = loss_on_device(ctx, x, y);
  Tensor dx = Tensor::empty(ctx, {rows, cols});
  bce_with_logits_backward(ctx, x, y, 1.0f, dx);
  const auto first_dx = dx.to_host(ctx);
  for (int run = 0; run < 3; ++run) {
    const float again = loss_on_device(ctx, x, y);
    EXPECT_EQ(std::memcmp(&again, &first, sizeof(float)), 0) << again << " vs " << first;
    bce_with_logits_backward(ctx, x, y, 1.0f, dx);
    EXPECT_EQ(dx.to_host(ctx), first_dx);
  }
}

TEST(Loss, IouOfEmptyUnionIsOne) {
  Context& ctx = testing::device();
  Tensor x = Tensor::from_host(ctx, {2, 3}, std::vector<float>(6, -5.0f));  // sigmoid(-5) < 0.2
  Tensor y = Tensor::zeros(ctx, {2, 3});
  const IouCounts c = ray_iou(ctx, x, y, 0.2f);
  EXPECT_EQ(c.intersection, 0);
  EXPECT_EQ(c.union_count, 0);
  EXPECT_EQ(c.iou(), 1.0);
  EXPECT_DOUBLE_EQ((IouCounts{3, 4}.iou()), 0.75);
}

TEST(Loss, RejectsBadShapesAndArguments) {
  Context& ctx = testing::device();
  Tensor x = Tensor::zeros(ctx, {4, 8}), y = Tensor::zeros(ctx, {4, 8}), loss = Tensor::zeros(ctx, {1});
  Tensor wrong = Tensor::zeros(ctx, {8, 4}), flat = Tensor::zeros(ctx, {32}), e = Tensor::zeros(ctx, {0, 8});
  EXPECT_THROW(bce_with_logits_forward(ctx, x, wrong, loss), Error);
  EXPECT_THROW(bce_with_logits_forward(ctx, flat, flat, loss), Error);
  EXPECT_THROW(bce_with_logits_forward(ctx, e, e, loss), Error);
  EXPECT_THROW(bce_with_logits_forward(ctx, x, y, y), Error);  // loss needs one element
  EXPECT_THROW(bce_with_logits_backward(ctx, x, y, 1.0f, wrong), Error);
  EXPECT_THROW(bce_with_logits_backward(ctx, x, y, NAN, x), Error);
  EXPECT_THROW(ray_iou(ctx, x, wrong, 0.5f), Error);
  EXPECT_THROW(ray_iou(ctx, x, y, 0.0f), Error);
  EXPECT_THROW(ray_iou(ctx, x, y, 1.0f), Error);
}

}  // namespace rayonet

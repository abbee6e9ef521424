#include "core/ops/normalize.hpp"
#include "tests/reference/normalize.hpp"
#include "tests/reference/numeric_grad.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

constexpr double kEps = 1e-12;

// Random rows; with three rows or more, row 1 is zero and row 2 has a norm (~1e-14 * sqrt(cols))
// below eps, both on the clamped branch.
std::vector<float> rows_with_clamped_norms(int rows, int cols, std::uint32_t seed) {
  std::vector<float> v = testing::random_vector(static_cast<std::size_t>(rows) * cols, seed);
  if (rows >= 3)
    for (int c = 0; c < cols; ++c) {
      v[static_cast<std::size_t>(cols) + c] = 0.0f;
      v[2 * static_cast<std::size_t>(cols) + c] *= 1e-14f;
    }
  return v;
}

}  // namespace

struct NormalizeCase {
  int rows, cols;
};

class NormalizeTest : public ::testing::TestWithParam<NormalizeCase> {};

// fp32 sums of `cols` squares and products carry relative error <= cols * 2^-24 (~1.5e-5 for
// 256; typically far less). Forward outputs are <= 1: atol 1e-6, rtol 2e-5. Backward outputs
// scale with |dy| / n and the clamped rows with 1 / eps = 1e12: relative error of the same
// order plus cancellation in dy - y (y . dy) against |dy| / n <= 1: atol 2e-6, rtol 2e-5.
TEST_P(NormalizeTest, ForwardAndBackwardMatchDoubleReference) {
  Context& ctx = testing::device();
  const NormalizeCase p = GetParam();
  const auto xv = rows_with_clamped_norms(p.rows, p.cols, 151);
  const auto gv = testing::random_vector(xv.size(), 152);
  const auto xd = reference::to_double(xv), gd = reference::to_double(gv);
  Tensor x = Tensor::from_host(ctx, {p.rows, p.cols}, xv), g = Tensor::from_host(ctx, {p.rows, p.cols}, gv);
  Tensor y = Tensor::empty(ctx, {p.rows, p.cols});
  l2_normalize_forward(ctx, x, y);
  EXPECT_TRUE(
      testing::all_close(y.to_host(ctx), reference::l2_normalize_forward(xd, p.rows, p.cols, kEps), 1e-6, 2e-5));
  Tensor dx = Tensor::empty(ctx, {p.rows, p.cols});
  l2_normalize_backward(ctx, x, g, dx);
  EXPECT_TRUE(
      testing::all_close(dx.to_host(ctx), reference::l2_normalize_backward(xd, gd, p.rows, p.cols, kEps), 2e-6, 2e-5));

  // In place: y over x, dx over dy.
  l2_normalize_backward(ctx, x, g, g);
  EXPECT_EQ(g.to_host(ctx), dx.to_host(ctx));
  const auto y_host = y.to_host(ctx);
  l2_normalize_forward(ctx, x, x);
  EXPECT_EQ(x.to_host(ctx), y_host);
}

INSTANTIATE_TEST_SUITE_P(Sizes, NormalizeTest,
                         ::testing::Values(NormalizeCase{1, 1}, NormalizeCase{7, 3}, NormalizeCase{33, 7},
                                           NormalizeCase{3, 256}, NormalizeCase{257, 256}),
                         [](const ::testing::TestParamInfo<NormalizeCase>& param_info) {
                           return std::to_string(param_info.param.rows) + "x" + std::to_string(param_info.param.cols);
                         });

// The reference backward against central differences of <forward(x), g>, on both branches:
// regular rows (smooth, error ~h^2 / n^3 < 1e-8) and a clamped row (linear: x / eps), whose
// gradient is 1e12-sized and is compared relatively.
TEST(Normalize, ReferenceBackwardMatchesFiniteDifferences) {
  const int rows = 4, cols = 5;
  auto x = reference::to_double(testing::random_vector(rows * cols, 161));
  const auto g = reference::to_double(testing::random_vector(rows * cols, 162));
  const auto fd = reference::numeric_gradient(
      [&](const std::vector<double>& xs) {
        return reference::dot(reference::l2_normalize_forward(xs, rows, cols, kEps), g);
      },
      x);
  const auto want = reference::l2_normalize_backward(x, g, rows, cols, kEps);
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(fd[i], want[i], 1e-7) << i;

  for (double& v : x) v *= 1e-14;  // every row now below eps
  const auto fd_clamped = reference::numeric_gradient(
      [&](const std::vector<double>& xs) {
        return reference::dot(reference::l2_normalize_forward(xs, rows, cols, kEps), g);
      },
      x, 1e-16);
  const auto want_clamped = reference::l2_normalize_backward(x, g, rows, cols, kEps);
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(fd_clamped[i], want_clamped[i], 1e-6 * 1e12) << i;
}

TEST(Normalize, RejectsBadShapesAndEps) {
  Context& ctx = testing::device();
  Tensor x = Tensor::zeros(ctx, {4, 6}), y = Tensor::zeros(ctx, {4, 6}), t = Tensor::zeros(ctx, {6, 4});
  Tensor flat = Tensor::zeros(ctx, {24}), e = Tensor::zeros(ctx, {0, 6});
  EXPECT_THROW(l2_normalize_forward(ctx, x, t), Error);
  EXPECT_THROW(l2_normalize_forward(ctx, flat, flat), Error);
  EXPECT_THROW(l2_normalize_forward(ctx, e, e), Error);
  EXPECT_THROW(l2_normalize_forward(ctx, x, y, 0.0f), Error);
  EXPECT_THROW(l2_normalize_backward(ctx, x, t, y), Error);
  EXPECT_THROW(l2_normalize_backward(ctx, x, y, t), Error);
}

}  // namespace rayonet

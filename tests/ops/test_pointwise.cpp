#include "core/ops/pointwise.hpp"
#include "tests/reference/numeric_grad.hpp"
#include "tests/reference/pointwise.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

// Values in [-1, -0.1] U [0.1, 1]: away from the ReLU kink, so finite differences with
// h = 1e-6 never straddle it.
std::vector<float> away_from_zero(std::size_t n, std::uint32_t seed) {
  std::vector<float> v = testing::random_vector(n, seed, 0.1f, 1.0f);
  const std::vector<float> sign = testing::random_vector(n, seed + 1);
  for (std::size_t i = 0; i < n; ++i) v[i] = sign[i] < 0 ? -v[i] : v[i];
  return v;
}

}  // namespace

class PointwiseTest : public ::testing::TestWithParam<Shape> {};

// ReLU and the masks are exact in fp32; add/axpy/scale round once (or twice for axpy without
// fma): relative error <= 2^-23, checked with rtol 1e-6.
TEST_P(PointwiseTest, MatchesDoubleReference) {
  Context& ctx = testing::device();
  const Shape shape = GetParam();
  const std::size_t n = static_cast<std::size_t>(shape_numel(shape));
  const auto xv = testing::random_vector(n, 11), yv = testing::random_vector(n, 12);
  const auto xd = reference::to_double(xv), yd = reference::to_double(yv);
  Tensor x = Tensor::from_host(ctx, shape, xv), y = Tensor::from_host(ctx, shape, yv), out = Tensor::empty(ctx, shape);

  relu_forward(ctx, x, out);
  const auto relu_out = out.to_host(ctx);
  EXPECT_TRUE(testing::all_close(relu_out, reference::relu_forward(xd), 0, 0));

  // The backward mask from the saved input and from the saved output agree.
  const auto want_dx = reference::relu_backward(xd, yd);
  relu_backward(ctx, x, y, out);
  EXPECT_TRUE(testing::all_close(out.to_host(ctx), want_dx, 0, 0));
  Tensor saved_out = Tensor::from_host(ctx, shape, relu_out);
  relu_backward(ctx, saved_out, y, out);
  EXPECT_TRUE(testing::all_close(out.to_host(ctx), want_dx, 0, 0));

  // relu_backward_sum: the mask of x over y + x (+ relu_out), rounded once per add.
  Tensor relu_t = Tensor::from_host(ctx, shape, relu_out);
  for (const bool three : {false, true}) {
    relu_backward_sum(ctx, x, y, x, three ? &relu_t : nullptr, out);
    std::vector<double> sum = reference::axpy(1.0, xd, yd);
    if (three) sum = reference::axpy(1.0, reference::to_double(relu_out), sum);
    EXPECT_TRUE(testing::all_close(out.to_host(ctx), reference::relu_backward(xd, sum), 1e-7, 2e-6)) << three;
  }

  add_forward(ctx, x, y, out);
  EXPECT_TRUE(testing::all_close(out.to_host(ctx), reference::axpy(1.0, xd, yd), 1e-7, 1e-6));

  scale_forward(ctx, x, -2.5f, out);
  EXPECT_TRUE(testing::all_close(out.to_host(ctx), reference::axpy(-2.5, xd, std::vector<double>(n)), 0, 1e-6));

  Tensor acc = Tensor::from_host(ctx, shape, yv);
  add_inplace(ctx, acc, x, 0.75f);
  EXPECT_TRUE(testing::all_close(acc.to_host(ctx), reference::axpy(0.75, xd, yd), 1e-7, 1e-6));

  fill(ctx, acc, 3.0f);
  EXPECT_TRUE(testing::all_close(acc.to_host(ctx), std::vector<double>(n, 3.0), 0, 0));

  // A fill of rows in the middle leaves the rows around them as they were.
  if (shape[0] >= 3) {
    Tensor rows = Tensor::from_host(ctx, shape, yv);
    Tensor middle = rows.slice_rows(1, shape[0] - 2);
    fill(ctx, middle, -1.5f);
    const std::vector<float> got = rows.to_host(ctx);
    const std::size_t row = got.size() / static_cast<std::size_t>(shape[0]);
    for (std::size_t i = 0; i < got.size(); ++i) {
      const bool inside = i >= row && i < got.size() - row;
      ASSERT_EQ(got[i], inside ? -1.5f : yv[i]) << "element " << i;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AwkwardSizes, PointwiseTest,
                         ::testing::Values(Shape{1}, Shape{7}, Shape{33}, Shape{257}, Shape{3, 7, 13},
                                           Shape{2, 64, 56, 56}),
                         [](const ::testing::TestParamInfo<Shape>& param_info) {
                           std::string s;
                           for (std::int64_t d : param_info.param) s += (s.empty() ? "" : "x") + std::to_string(d);
                           return s;
                         });

// Outputs may alias inputs: in-place ReLU, residual add into one operand, gradient masking
// in place.
TEST(Pointwise, InPlace) {
  Context& ctx = testing::device();
  const auto xv = testing::random_vector(257, 21), yv = testing::random_vector(257, 22);
  const auto xd = reference::to_double(xv), yd = reference::to_double(yv);
  Tensor x = Tensor::from_host(ctx, {257}, xv), y = Tensor::from_host(ctx, {257}, yv);
  add_forward(ctx, x, y, y);
  EXPECT_TRUE(testing::all_close(y.to_host(ctx), reference::axpy(1.0, xd, yd), 1e-7, 1e-6));
  relu_backward(ctx, x, y, y);
  EXPECT_TRUE(
      testing::all_close(y.to_host(ctx), reference::relu_backward(xd, reference::axpy(1.0, xd, yd)), 1e-7, 1e-6));
  relu_forward(ctx, x, x);
  EXPECT_TRUE(testing::all_close(x.to_host(ctx), reference::relu_forward(xd), 0, 0));
}

// The reference backward is the gradient of <relu(x), g>: central differences agree to
// ~1e-10 (the function is linear on each side of the kink, so only rounding remains).
TEST(Pointwise, ReferenceReluBackwardMatchesFiniteDifferences) {
  const auto x = reference::to_double(away_from_zero(33, 31));
  const auto g = reference::to_double(testing::random_vector(33, 32));
  const auto fd = reference::numeric_gradient(
      [&](const std::vector<double>& xs) { return reference::dot(reference::relu_forward(xs), g); }, x);
  const auto want = reference::relu_backward(x, g);
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(fd[i], want[i], 1e-8) << i;
}

TEST(Pointwise, RejectsMismatchedAndEmptyTensors) {
  Context& ctx = testing::device();
  Tensor a = Tensor::zeros(ctx, {4, 5}), b = Tensor::zeros(ctx, {5, 4}), c = Tensor::zeros(ctx, {4, 5});
  Tensor e = Tensor::zeros(ctx, {0, 5});
  EXPECT_THROW(relu_forward(ctx, a, b), Error);  // same size, different shape
  EXPECT_THROW(relu_forward(ctx, e, e), Error);
  EXPECT_THROW(relu_backward(ctx, a, c, b), Error);
  EXPECT_THROW(relu_backward(ctx, b, a, c), Error);
  EXPECT_THROW(add_forward(ctx, a, b, c), Error);
  EXPECT_THROW(add_forward(ctx, a, c, b), Error);
  EXPECT_THROW(add_inplace(ctx, a, b), Error);
  EXPECT_THROW(scale_forward(ctx, a, 2.0f, b), Error);
  EXPECT_THROW(fill(ctx, e, 0.0f), Error);
}

}  // namespace rayonet

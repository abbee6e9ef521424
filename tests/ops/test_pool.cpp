#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <tuple>
#include <utility>

#include "core/ops/pool.hpp"
#include "tests/reference/pool.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

using reference::PoolDims;

Shape x_shape(const PoolDims& d) { return {d.n, d.c, d.h, d.w}; }
Shape y_shape(const PoolDims& d) { return {d.n, d.c, d.oh(), d.ow()}; }
MaxPool2dParams params_of(const PoolDims& d) { return {d.kernel, d.stride, d.pad}; }

// A gradient pixel sums at most ceil(kernel / stride)^2 fp32 values of size ~1.
constexpr double kAtol = 1e-6, kRtol = 1e-6;

// Values in {-1, 0, 1}: most windows have ties, which the first maximum must win.
std::vector<float> with_ties(std::size_t n, std::uint32_t seed) {
  std::vector<float> v = testing::random_vector(n, seed);
  for (float& x : v) x = std::round(x);
  return v;
}

class MaxPool2dTest : public ::testing::TestWithParam<PoolDims> {};

// Runs check with the stem pool's row kernels and with the generic ones (the device profile's
// pool_row_kernels), then restores the profile.
void with_each_pool_kernel(Context& ctx, const std::function<void()>& check) {
  const DeviceProfile saved = ctx.profile();
  for (const int rows : {1, 0}) {
    DeviceProfile p = saved;
    p.pool_row_kernels = rows;
    ctx.set_profile(p);
    SCOPED_TRACE(rows ? "row kernels" : "generic kernels");
    check();
  }
  ctx.set_profile(saved);
}

TEST_P(MaxPool2dTest, ForwardMatchesReferenceExactly) {
  const PoolDims d = GetParam();
  Context& ctx = testing::device();
  with_each_pool_kernel(ctx, [&] {
    for (const auto& x : {testing::random_vector(d.x_size(), 31), with_ties(d.x_size(), 32)}) {
      const MaxPool2dResult r = maxpool2d_forward(ctx, Tensor::from_host(ctx, x_shape(d), x), params_of(d));
      ASSERT_EQ(r.output.shape(), y_shape(d));
      const auto want = reference::maxpool2d_forward(d, x);
      EXPECT_TRUE(testing::all_close(r.output.to_host(ctx), want.y, 0, 0));  // a max is exact
      EXPECT_EQ(ctx.download(r.indices), want.indices);
    }
  });
}

TEST_P(MaxPool2dTest, BackwardMatchesReference) {
  const PoolDims d = GetParam();
  Context& ctx = testing::device();
  const auto x = with_ties(d.x_size(), 33);
  const auto dy = testing::random_vector(d.y_size(), 34);
  const auto want = reference::maxpool2d_backward(d, dy, reference::maxpool2d_forward(d, x).indices);
  with_each_pool_kernel(ctx, [&] {
    const MaxPool2dResult r = maxpool2d_forward(ctx, Tensor::from_host(ctx, x_shape(d), x), params_of(d));
    const Tensor dx =
        maxpool2d_backward(ctx, Tensor::from_host(ctx, y_shape(d), dy), r.indices, x_shape(d), params_of(d));
    ASSERT_EQ(dx.shape(), x_shape(d));
    EXPECT_TRUE(testing::all_close(dx.to_host(ctx), want, kAtol, kRtol));
  });
}

// The stem's epilogue: (pool gradient + add) where relu_output > 0, else 0. relu_output has
// ties at 0 and negative values, so both sides of the mask are taken.
TEST_P(MaxPool2dTest, BackwardEpilogueAddsThenMasks) {
  const PoolDims d = GetParam();
  Context& ctx = testing::device();
  const auto x = with_ties(d.x_size(), 37);
  const auto dy = testing::random_vector(d.y_size(), 38), add = testing::random_vector(d.x_size(), 39);
  const auto relu_output = with_ties(d.x_size(), 40);
  const Tensor add_t = Tensor::from_host(ctx, x_shape(d), add), relu_t = Tensor::from_host(ctx, x_shape(d), relu_output);
  MaxPoolBackwardEpilogue epilogue;
  epilogue.add = &add_t;
  epilogue.relu_output = &relu_t;
  std::vector<double> want = reference::maxpool2d_backward(d, dy, reference::maxpool2d_forward(d, x).indices);
  for (std::size_t i = 0; i < want.size(); ++i) want[i] = relu_output[i] > 0.0f ? want[i] + add[i] : 0.0;
  with_each_pool_kernel(ctx, [&] {
    const MaxPool2dResult r = maxpool2d_forward(ctx, Tensor::from_host(ctx, x_shape(d), x), params_of(d));
    const Tensor dx = maxpool2d_backward(ctx, Tensor::from_host(ctx, y_shape(d), dy), r.indices, x_shape(d),
                                         params_of(d), epilogue);
    EXPECT_TRUE(testing::all_close(dx.to_host(ctx), want, kAtol, kRtol));
  });
}

TEST_P(MaxPool2dTest, RunsAreBitwiseIdentical) {
  const PoolDims d = GetParam();
  Context& ctx = testing::device();
  const Tensor x = Tensor::from_host(ctx, x_shape(d), with_ties(d.x_size(), 35));
  const Tensor dy = Tensor::from_host(ctx, y_shape(d), testing::random_vector(d.y_size(), 36));
  const auto run = [&] {
    const MaxPool2dResult r = maxpool2d_forward(ctx, x, params_of(d));
    return std::make_tuple(r.output.to_host(ctx), ctx.download(r.indices),
                           maxpool2d_backward(ctx, dy, r.indices, x.shape(), params_of(d)).to_host(ctx));
  };
  EXPECT_EQ(run(), run());
}

// ResNet's 3x3 / 2 / pad 1 on awkward sizes (odd, even, non-square, smaller than a tile) and
// at the stem's 112 x 112, and two other configurations so that the kernels' window
// arithmetic is not tied to it.
INSTANTIATE_TEST_SUITE_P(Shapes, MaxPool2dTest,
                         ::testing::Values(PoolDims{1, 1, 7, 7, 3, 2, 1}, PoolDims{3, 7, 13, 13, 3, 2, 1},
                                           PoolDims{1, 33, 33, 33, 3, 2, 1}, PoolDims{3, 3, 14, 7, 3, 2, 1},
                                           PoolDims{1, 1, 1, 1, 3, 2, 1}, PoolDims{2, 3, 8, 9, 2, 2, 0},
                                           PoolDims{2, 3, 9, 9, 3, 1, 1}, PoolDims{1, 2, 112, 112, 3, 2, 1}),
                         [](const ::testing::TestParamInfo<PoolDims>& param_info) {
                           const PoolDims& d = param_info.param;
                           return "k" + std::to_string(d.kernel) + "s" + std::to_string(d.stride) + "p" +
                                  std::to_string(d.pad) + "_n" + std::to_string(d.n) + "c" + std::to_string(d.c) + "_" +
                                  std::to_string(d.h) + "x" + std::to_string(d.w);
                         });

// Distinct input values 0.01 apart, so that a step of 1e-4 never changes a window's winner
// and the max is locally linear: central differences are exact up to rounding.
TEST(MaxPool2dReference, BackwardMatchesFiniteDifferences) {
  const PoolDims d{2, 2, 7, 6, 3, 2, 1};
  std::vector<double> x(d.x_size());
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 0.01 * static_cast<double>(i);
  std::shuffle(x.begin(), x.end(), std::mt19937(41));
  const auto g = testing::random_vector(d.y_size(), 42);
  const auto loss = [&] {
    const auto y = reference::maxpool2d_forward(d, x).y;
    double l = 0;
    for (std::size_t i = 0; i < y.size(); ++i) l += y[i] * g[i];
    return l;
  };
  constexpr double h = 1e-4;
  std::vector<float> numeric(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double saved = x[i];
    x[i] = saved + h;
    const double up = loss();
    x[i] = saved - h;
    numeric[i] = static_cast<float>((up - loss()) / (2 * h));
    x[i] = saved;
  }
  EXPECT_TRUE(testing::all_close(
      numeric, reference::maxpool2d_backward(d, g, reference::maxpool2d_forward(d, x).indices), 1e-5, 1e-5));
}

TEST(MaxPool2d, RejectsInvalidArgumentsBeforeEnqueueing) {
  Context& ctx = testing::device();
  const Tensor x = Tensor::zeros(ctx, {2, 3, 8, 8});
  const MaxPool2dResult r = maxpool2d_forward(ctx, x);
  const auto rejects = [](const std::function<void()>& f) { EXPECT_THROW(f(), Error); };
  rejects([&] { maxpool2d_forward(ctx, x.view({6, 8, 8})); });
  rejects([&] { maxpool2d_forward(ctx, Tensor::zeros(ctx, {2, 0, 8, 8})); });
  for (const MaxPool2dParams bad : {MaxPool2dParams{0, 2, 0}, MaxPool2dParams{3, 0, 1}, MaxPool2dParams{3, 2, -1},
                                    MaxPool2dParams{3, 2, 2}, MaxPool2dParams{9, 1, 0}}) {
    rejects([&] { maxpool2d_forward(ctx, x, bad); });
    rejects([&] { maxpool2d_backward(ctx, r.output, r.indices, x.shape(), bad); });
  }
  rejects([&] { maxpool2d_backward(ctx, Tensor::zeros(ctx, {2, 3, 4, 3}), r.indices, x.shape()); });
  rejects([&] { maxpool2d_backward(ctx, r.output, r.indices, {2, 3, 9, 9, 1}); });
  rejects([&] { maxpool2d_backward(ctx, r.output, r.indices.slice(0, 5), x.shape()); });
  rejects([&] { maxpool2d_backward(ctx, r.output, r.indices, {2, 3, 0, 8}); });
  ctx.finish();
}

TEST(GlobalAvgPool, ForwardAndBackwardMatchReference) {
  Context& ctx = testing::device();
  for (const PoolDims d :
       {PoolDims{1, 1, 1, 1, 0, 0, 0}, PoolDims{3, 33, 7, 7, 0, 0, 0}, PoolDims{2, 7, 13, 33, 0, 0, 0}}) {
    SCOPED_TRACE(shape_string(x_shape(d)));
    const auto x = testing::random_vector(d.x_size(), 51);
    const auto dy = testing::random_vector(d.planes(), 52);
    const Tensor y = global_avgpool_forward(ctx, Tensor::from_host(ctx, x_shape(d), x));
    ASSERT_EQ(y.shape(), (Shape{d.n, d.c}));
    // A mean of H * W fp32 values in [-1, 1): the running sum errs by at most H * W * u each step.
    EXPECT_TRUE(
        testing::all_close(y.to_host(ctx), reference::global_avgpool_forward(d, x), 1e-6 * (1 + d.hw() / 64.0), 1e-6));
    const Tensor dx = global_avgpool_backward(ctx, Tensor::from_host(ctx, {d.n, d.c}, dy), x_shape(d));
    ASSERT_EQ(dx.shape(), x_shape(d));
    EXPECT_TRUE(testing::all_close(dx.to_host(ctx), reference::global_avgpool_backward(d, dy), 0, 1e-6));
  }
}

TEST(GlobalAvgPoolReference, BackwardMatchesFiniteDifferences) {
  const PoolDims d{2, 3, 5, 4, 0, 0, 0};
  const auto to_double = [](const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); };
  std::vector<double> x = to_double(testing::random_vector(d.x_size(), 53));
  const auto g = testing::random_vector(d.planes(), 54);
  const auto loss = [&] {
    const auto y = reference::global_avgpool_forward(d, x);
    double l = 0;
    for (std::size_t i = 0; i < y.size(); ++i) l += y[i] * g[i];
    return l;
  };
  constexpr double h = 1e-3;
  std::vector<float> numeric(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double saved = x[i];
    x[i] = saved + h;
    const double up = loss();
    x[i] = saved - h;
    numeric[i] = static_cast<float>((up - loss()) / (2 * h));
    x[i] = saved;
  }
  EXPECT_TRUE(testing::all_close(numeric, reference::global_avgpool_backward(d, g), 1e-6, 1e-5));
}

TEST(GlobalAvgPool, RunsAreBitwiseIdentical) {
  Context& ctx = testing::device();
  const Tensor x = Tensor::from_host(ctx, {3, 7, 13, 13}, testing::random_vector(3 * 7 * 13 * 13, 55));
  const Tensor dy = Tensor::from_host(ctx, {3, 7}, testing::random_vector(21, 56));
  const auto run = [&] {
    return std::make_pair(global_avgpool_forward(ctx, x).to_host(ctx),
                          global_avgpool_backward(ctx, dy, x.shape()).to_host(ctx));
  };
  EXPECT_EQ(run(), run());
}

TEST(GlobalAvgPool, RejectsInvalidArgumentsBeforeEnqueueing) {
  Context& ctx = testing::device();
  const auto rejects = [](const std::function<void()>& f) { EXPECT_THROW(f(), Error); };
  rejects([&] { global_avgpool_forward(ctx, Tensor::zeros(ctx, {2, 3, 8})); });
  rejects([&] { global_avgpool_forward(ctx, Tensor::zeros(ctx, {2, 3, 0, 8})); });
  const Tensor dy = Tensor::zeros(ctx, {2, 3});
  rejects([&] { global_avgpool_backward(ctx, dy, {2, 4, 8, 8}); });
  rejects([&] { global_avgpool_backward(ctx, dy.view({6}), {2, 3, 8, 8}); });
  rejects([&] { global_avgpool_backward(ctx, dy, {2, 3, 8}); });
  rejects([&] { global_avgpool_backward(ctx, Tensor::zeros(ctx, {0, 3}), {0, 3, 8, 8}); });
  ctx.finish();
}

}  // namespace

}  // namespace rayonet

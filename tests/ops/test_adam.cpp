#include "core/ops/adam.hpp"
#include "tests/reference/adam.hpp"
#include "tests/reference/numeric_grad.hpp"
#include "tests/testing.hpp"

namespace rayonet {

// Five steps on 257 parameters with fresh gradients each step, some of them tiny (1e-6, where
// eps matters in the denominator) and some zero, against torch's formula in double.
// Each update moves p by at most ~lr, computed with relative error ~1e-6, and the moments
// carry ~1e-7 relative error from step to step: p within 1e-6 * lr * steps, m and v within
// rtol 1e-5.
TEST(Adam, SeveralStepsMatchTorchFormulaInDouble) {
  Context& ctx = testing::device();
  const std::size_t n = 257;
  const double lr = 1e-3;
  const auto p0 = testing::random_vector(n, 71);
  Tensor p = Tensor::from_host(ctx, {static_cast<std::int64_t>(n)}, p0);
  Tensor g = Tensor::empty(ctx, {static_cast<std::int64_t>(n)});
  Tensor m = Tensor::zeros(ctx, {static_cast<std::int64_t>(n)}), v = Tensor::zeros(ctx, {static_cast<std::int64_t>(n)});
  reference::AdamState ref{reference::to_double(p0), std::vector<double>(n), std::vector<double>(n)};
  AdamConfig config;
  config.lr = lr;
  const int steps = 5;
  for (int step = 1; step <= steps; ++step) {
    auto gv = testing::random_vector(n, 80 + step);
    for (std::size_t i = 0; i < n; i += 5) gv[i] *= 1e-6f;
    gv[3] = 0.0f;
    ctx.write(g.buffer(), gv.data());
    adam_step(ctx, p, g, m, v, step, config);
    reference::adam_step(ref, reference::to_double(gv), step, lr);
  }
  EXPECT_TRUE(testing::all_close(p.to_host(ctx), ref.p, 1e-6 * lr * steps, 1e-6));
  EXPECT_TRUE(testing::all_close(m.to_host(ctx), ref.m, 1e-12, 1e-5));
  EXPECT_TRUE(testing::all_close(v.to_host(ctx), ref.v, 1e-18, 1e-5));
}

TEST(Adam, ZeroGrad) {
  Context& ctx = testing::device();
  Tensor g = Tensor::from_host(ctx, {3, 7}, testing::random_vector(21, 91));
  zero_grad(ctx, g);
  EXPECT_EQ(g.to_host(ctx), std::vector<float>(21, 0.0f));
}

TEST(Adam, RejectsBadArguments) {
  Context& ctx = testing::device();
  Tensor p = Tensor::zeros(ctx, {8}), g = Tensor::zeros(ctx, {8}), m = Tensor::zeros(ctx, {8}),
         v = Tensor::zeros(ctx, {8});
  Tensor short_v = Tensor::zeros(ctx, {7}), e = Tensor::zeros(ctx, {0});
  EXPECT_THROW(adam_step(ctx, p, g, m, short_v, 1), Error);
  EXPECT_THROW(adam_step(ctx, e, e, e, e, 1), Error);
  EXPECT_THROW(adam_step(ctx, p, g, m, v, 0), Error);  // steps count from 1
  AdamConfig bad;
  bad.beta2 = 1.0;
  EXPECT_THROW(adam_step(ctx, p, g, m, v, 1, bad), Error);
  bad = {};
  bad.lr = -1e-3;
  EXPECT_THROW(adam_step(ctx, p, g, m, v, 1, bad), Error);
  EXPECT_THROW(zero_grad(ctx, e), Error);
}

}  // namespace rayonet

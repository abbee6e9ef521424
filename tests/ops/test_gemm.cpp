#include <Eigen/Dense>

#include "core/ops/gemm.hpp"
#include "tests/testing.hpp"

namespace rayonet {

using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

static Mat to_mat(const std::vector<float>& v, std::int64_t rows, std::int64_t cols) {
  Mat m(rows, cols);
  for (std::int64_t i = 0; i < rows * cols; ++i) m.data()[i] = v[static_cast<std::size_t>(i)];
  return m;
}

struct GemmCase {
  int m, n, k;
  bool ta, tb, bias, relu;
  float alpha, beta;
};

class GemmTest : public ::testing::TestWithParam<GemmCase> {};

// fp32 accumulation over K terms of size ~1: error grows like sqrt(K) * eps; 1e-4 * (1 + K/64)
// leaves room for any summation order.
TEST_P(GemmTest, MatchesEigenDouble) {
  const GemmCase p = GetParam();
  Context& ctx = testing::device();
  const auto av = testing::random_vector(static_cast<std::size_t>(p.m) * p.k, 1);
  const auto bv = testing::random_vector(static_cast<std::size_t>(p.k) * p.n, 2);
  const auto cv = testing::random_vector(static_cast<std::size_t>(p.m) * p.n, 3);
  const auto biasv = testing::random_vector(static_cast<std::size_t>(p.n), 4);
  Tensor a = Tensor::from_host(ctx, p.ta ? Shape{p.k, p.m} : Shape{p.m, p.k}, av);
  Tensor b = Tensor::from_host(ctx, p.tb ? Shape{p.n, p.k} : Shape{p.k, p.n}, bv);
  Tensor c = Tensor::from_host(ctx, {p.m, p.n}, cv);
  Tensor bias = Tensor::from_host(ctx, {p.n}, biasv);
  GemmEpilogue ep;
  ep.bias = p.bias ? &bias : nullptr;
  ep.relu = p.relu;
  gemm(ctx, p.ta ? Transpose::Yes : Transpose::No, p.tb ? Transpose::Yes : Transpose::No, p.alpha, a, b, p.beta, c,
       ep);

  Mat A = p.ta ? Mat(to_mat(av, p.k, p.m).transpose()) : to_mat(av, p.m, p.k);
  Mat B = p.tb ? Mat(to_mat(bv, p.n, p.k).transpose()) : to_mat(bv, p.k, p.n);
  Mat C = p.alpha * (A * B) + p.beta * to_mat(cv, p.m, p.n);
  if (p.bias) C.rowwise() += to_mat(biasv, 1, p.n).row(0);
  if (p.relu) C = C.cwiseMax(0.0);
  std::vector<double> want(C.data(), C.data() + C.size());
  EXPECT_TRUE(testing::all_close(c.to_host(ctx), want, 1e-4 * (1 + p.k / 64.0), 1e-4));
}

INSTANTIATE_TEST_SUITE_P(
    AwkwardSizes, GemmTest,
    ::testing::Values(GemmCase{1, 1, 1, false, false, false, false, 1, 0}, GemmCase{7, 33, 257, false, false, false, false, 1, 0},
                      GemmCase{33, 7, 1, true, false, false, false, 1, 0}, GemmCase{257, 33, 7, false, true, false, false, 0.5f, 1},
                      GemmCase{33, 257, 65, true, true, true, false, 1, 0}, GemmCase{3, 258, 256, false, false, true, true, 1, 0},
                      GemmCase{130, 64, 258, false, true, true, true, 1.5f, -0.5f}),
    [](const ::testing::TestParamInfo<GemmCase>& param_info) {
      const GemmCase& p = param_info.param;
      return std::to_string(p.m) + "x" + std::to_string(p.n) + "x" + std::to_string(p.k) + (p.ta ? "_TA" : "") +
             (p.tb ? "_TB" : "") + (p.bias ? "_bias" : "") + (p.relu ? "_relu" : "") + "_" + std::to_string(param_info.index);
    });

TEST(Gemm, RejectsMismatchedAndEmptyShapesBeforeEnqueueing) {
  Context& ctx = testing::device();
  Tensor a = Tensor::zeros(ctx, {4, 5}), b = Tensor::zeros(ctx, {6, 3}), c = Tensor::zeros(ctx, {4, 3});
  EXPECT_THROW(gemm(ctx, Transpose::No, Transpose::No, 1, a, b, 0, c), Error);
  Tensor e = Tensor::zeros(ctx, {0, 5});
  Tensor ce = Tensor::zeros(ctx, {0, 3});
  Tensor b5 = Tensor::zeros(ctx, {5, 3});
  EXPECT_THROW(gemm(ctx, Transpose::No, Transpose::No, 1, e, b5, 0, ce), Error);
  Tensor wrong_bias = Tensor::zeros(ctx, {4});
  GemmEpilogue ep;
  ep.bias = &wrong_bias;
  EXPECT_THROW(gemm(ctx, Transpose::No, Transpose::No, 1, a, b5, 0, c, ep), Error);
  // A leading dimension below the width, and a view past the end of its buffer.
  GemmShape s;
  s.m = 4;
  s.n = 3;
  s.k = 5;
  EXPECT_THROW(gemm(ctx, s, {&a.buffer(), 0, 4}, {&b5.buffer(), 0, 3}, {&c.buffer(), 0, 3}), Error);
  EXPECT_THROW(gemm(ctx, s, {&a.buffer(), 1, 5}, {&b5.buffer(), 0, 3}, {&c.buffer(), 0, 3}), Error);
}

}  // namespace rayonet

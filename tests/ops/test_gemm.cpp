#include <Eigen/Dense>

#include <cmath>
#include <cstring>
#include <tuple>
#include <utility>

#include "core/ops/gemm.hpp"
#include "tests/reference/gemm.hpp"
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

// Error bound: with inputs uniform in [-1, 1), fp32 accumulation over K terms errs by about
// eps * sqrt(K) * |partial sums| ~ 6e-8 * K / 5 for sequential sums, so an absolute
// 1e-4 * (1 + K / 64) plus 1e-4 relative leaves room for any summation order (split-K
// included), while a wrong tile or a lost K chunk (off by ~sqrt(chunk / 9) >= 10) fails.
static double gemm_atol(int k) { return 1e-4 * (1 + k / 64.0); }
constexpr double kGemmRtol = 1e-4;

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
  EXPECT_TRUE(testing::all_close(c.to_host(ctx), want, gemm_atol(p.k), kGemmRtol));
}

INSTANTIATE_TEST_SUITE_P(
    AwkwardSizes, GemmTest,
    ::testing::Values(GemmCase{1, 1, 1, false, false, false, false, 1, 0}, GemmCase{7, 33, 257, false, false, false, false, 1, 0},
                      GemmCase{33, 7, 1, true, false, false, false, 1, 0}, GemmCase{257, 33, 7, false, true, false, false, 0.5f, 1},
                      GemmCase{33, 257, 65, true, true, true, false, 1, 0}, GemmCase{3, 258, 256, false, false, true, true, 1, 0},
                      GemmCase{130, 64, 258, false, true, true, true, 1.5f, -0.5f},
                      // Tiles are 8 x 32 (8 x 16 when N <= 16); B is packed unless it is not transposed, N % 32 == 0
                      // and K * N > 2^20.
                      GemmCase{7, 7, 7, true, true, false, false, 1, 0},                   // one partial 8 x 16 tile
                      GemmCase{257, 258, 33, false, false, false, false, 1, 0},            // N ragged: packed B
                      GemmCase{258, 64, 257, false, false, true, true, 1, 0.5f},           // M ragged
                      GemmCase{33, 96, 258, true, false, false, false, -1, 0},             // TN
                      GemmCase{65, 16, 300, false, true, false, true, 1, -0.25f},          // 8 x 16 tiles, N whole
                      GemmCase{300, 1, 258, false, false, true, false, 1, 0},              // N = 1
                      GemmCase{1, 258, 257, false, true, true, true, 1, 0},                // one row
                      GemmCase{16, 64, 4096, false, false, false, false, 1, 0},            // split K, packed B
                      GemmCase{33, 288, 4000, true, false, true, true, 1, -1},            // TN, direct B
                      GemmCase{9, 32, 40000, false, false, true, true, 1, 0.5f},         // split K, direct B
                      GemmCase{40, 33, 5000, true, false, true, true, 0.75f, -0.5f},       // split K, packed B
                      GemmCase{9, 16, 70000, true, true, false, false, 1, 0}),             // split K at its cap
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

// Strided and batched views: every matrix sits at a nonzero offset inside a buffer that is
// itself a slice of a larger block, with leading dimensions above the widths and gaps
// between batch matrices. C's elements outside the views must be left alone.
struct StridedCase {
  const char* name;
  int m, n, k;
  bool ta, tb, bias, relu;
  float alpha, beta;
  int batch;
};

class GemmStridedTest : public ::testing::TestWithParam<StridedCase> {};

TEST_P(GemmStridedTest, MatchesReferenceAndKeepsOutsideOfViews) {
  const StridedCase p = GetParam();
  Context& ctx = testing::device();
  GemmShape s;
  s.m = p.m;
  s.n = p.n;
  s.k = p.k;
  s.trans_a = p.ta ? Transpose::Yes : Transpose::No;
  s.trans_b = p.tb ? Transpose::Yes : Transpose::No;
  s.alpha = p.alpha;
  s.beta = p.beta;

  struct Stored {
    std::vector<float> host;
    Buffer<float> device;
    reference::HostMatrix view;
  };
  // rows x cols stored with ld = cols + pad, starting `offset` floats into a buffer that
  // begins 5 floats into its block.
  const auto make = [&](std::int64_t rows, std::int64_t cols, int pad, int offset, int gap, std::uint32_t seed) {
    Stored st;
    st.view.ld = cols + pad;
    st.view.offset = offset;
    st.view.stride = rows * st.view.ld + gap;
    const std::int64_t total = offset + p.batch * st.view.stride;
    st.host = testing::random_vector(static_cast<std::size_t>(total), seed);
    st.view.data = &st.host;
    st.device = ctx.alloc<float>(static_cast<std::size_t>(total) + 5).slice(5, static_cast<std::size_t>(total));
    ctx.write(st.device, st.host.data());
    return st;
  };
  Stored a = p.ta ? make(p.k, p.m, 3, 11, 2, 1) : make(p.m, p.k, 3, 11, 2, 1);
  Stored b = p.tb ? make(p.n, p.k, 5, 13, 1, 2) : make(p.k, p.n, 5, 13, 1, 2);
  Stored c = make(p.m, p.n, 7, 17, 3, 3);
  const auto bias_host = testing::random_vector(static_cast<std::size_t>(p.n) + 3, 4);
  const Tensor bias = Tensor::from_host(ctx, {p.n + 3}, bias_host).slice_rows(3, p.n);
  const std::vector<float> bias_values(bias_host.begin() + 3, bias_host.end());
  GemmEpilogue ep;
  ep.bias = p.bias ? &bias : nullptr;
  ep.relu = p.relu;

  gemm_strided_batched(ctx, s, {&a.device, a.view.offset, a.view.ld}, a.view.stride,
                       {&b.device, b.view.offset, b.view.ld}, b.view.stride, {&c.device, c.view.offset, c.view.ld},
                       c.view.stride, p.batch, ep);
  const auto want = reference::gemm_strided_batched(s, a.view, b.view, c.host, c.view, p.batch,
                                                    p.bias ? &bias_values : nullptr, p.relu);
  EXPECT_TRUE(testing::all_close(ctx.download(c.device), want, gemm_atol(p.k), kGemmRtol));
}

INSTANTIATE_TEST_SUITE_P(
    Views, GemmStridedTest,
    ::testing::Values(StridedCase{"NN_packed", 33, 64, 40, false, false, false, false, 1, 0, 1},
                      StridedCase{"TT_packed", 20, 33, 19, true, true, false, false, 1, 0, 1},
                      StridedCase{"NT_batch3_bias_relu_beta", 37, 48, 70, false, true, true, true, 1, 0.75f, 3},
                      StridedCase{"TN_batch3_bias_relu_beta", 17, 32, 50, true, false, true, true, -0.5f, 1.5f, 3},
                      StridedCase{"NN_batch3_split_k_bias_relu_beta", 10, 40, 4500, false, false, true, true, 1, -1, 3},
                      StridedCase{"TN_split_k_direct_b", 24, 32, 40000, true, false, false, false, 1, 0, 1},
                      StridedCase{"NN_batch3_direct_b", 9, 288, 4000, false, false, true, true, 1, 0.5f, 3},
                      StridedCase{"K0_beta_bias", 5, 20, 0, false, false, true, false, 1, 2, 1}),
    [](const ::testing::TestParamInfo<StridedCase>& param_info) { return std::string(param_info.param.name); });

// Tensors that are row slices of larger ones start at nonzero offsets in their blocks.
TEST(Gemm, TensorRowSlices) {
  Context& ctx = testing::device();
  const int m = 19, n = 40, k = 23;
  const auto av = testing::random_vector(static_cast<std::size_t>(m + 2) * k, 1);
  const auto bv = testing::random_vector(static_cast<std::size_t>(n + 1) * k, 2);
  Tensor a = Tensor::from_host(ctx, {m + 2, k}, av).slice_rows(2, m);
  Tensor b = Tensor::from_host(ctx, {n + 1, k}, bv).slice_rows(1, n);
  Tensor c_full = Tensor::zeros(ctx, {m + 3, n});
  Tensor c = c_full.slice_rows(3, m);
  gemm(ctx, Transpose::No, Transpose::Yes, 1, a, b, 0, c);

  const Mat A = to_mat(std::vector<float>(av.begin() + 2 * k, av.end()), m, k);
  const Mat B = to_mat(std::vector<float>(bv.begin() + k, bv.end()), n, k);
  const Mat C = A * B.transpose();
  std::vector<double> want(static_cast<std::size_t>(3 * n), 0.0);
  want.insert(want.end(), C.data(), C.data() + C.size());
  EXPECT_TRUE(testing::all_close(c_full.to_host(ctx), want, gemm_atol(k), kGemmRtol));
}

// gemm_sum_partials adds its matrices in order onto beta * C: the float sums of the host,
// added in the same order, bit for bit (N = 37 ends inside a vector); a count that runs past
// the buffer or an empty problem is refused before anything is enqueued.
TEST(Gemm, SumOfPartialsAddsInOrder) {
  Context& ctx = testing::device();
  const int count = 5, m = 9, n = 37;
  const auto pv = testing::random_vector(static_cast<std::size_t>(count) * m * n, 1);
  const auto cv = testing::random_vector(static_cast<std::size_t>(m) * n, 2);
  const Tensor partials = Tensor::from_host(ctx, {count * m * n}, pv);
  for (const float beta : {0.0f, 1.0f, -0.5f}) {
    Tensor c = Tensor::from_host(ctx, {m, n}, cv);
    gemm_sum_partials(ctx, partials.buffer(), count, m, n, beta, {&c.buffer(), 0, n});
    std::vector<float> want(cv.size());
    for (std::size_t i = 0; i < want.size(); ++i) {
      float acc = pv[i];
      for (int s = 1; s < count; ++s) acc += pv[static_cast<std::size_t>(s) * m * n + i];
      want[i] = beta != 0.0f ? std::fma(beta, cv[i], acc) : acc;
    }
    const auto got = c.to_host(ctx);
    EXPECT_EQ(std::memcmp(got.data(), want.data(), want.size() * sizeof(float)), 0) << "beta " << beta;
  }
  Tensor c = Tensor::zeros(ctx, {m, n});
  EXPECT_THROW(gemm_sum_partials(ctx, partials.buffer(), count + 1, m, n, 0.0f, {&c.buffer(), 0, n}), Error);
  EXPECT_THROW(gemm_sum_partials(ctx, partials.buffer(), 0, m, n, 0.0f, {&c.buffer(), 0, n}), Error);
}

// The split-K path sums its partials in a fixed order: two runs agree bit for bit.
TEST(Gemm, SplitKIsBitwiseDeterministic) {
  Context& ctx = testing::device();
  const int m = 256, n = 256, k = 8192;  // the weight-gradient form: 256 tiles, 16 splits, B read in place
  Tensor a = Tensor::from_host(ctx, {k, m}, testing::random_vector(static_cast<std::size_t>(k) * m, 1));
  Tensor b = Tensor::from_host(ctx, {k, n}, testing::random_vector(static_cast<std::size_t>(k) * n, 2));
  Tensor c1 = Tensor::zeros(ctx, {m, n}), c2 = Tensor::zeros(ctx, {m, n});
  gemm(ctx, Transpose::Yes, Transpose::No, 1, a, b, 0, c1);
  gemm(ctx, Transpose::Yes, Transpose::No, 1, a, b, 0, c2);
  const auto r1 = c1.to_host(ctx), r2 = c2.to_host(ctx);
  EXPECT_EQ(std::memcmp(r1.data(), r2.data(), r1.size() * sizeof(float)), 0);
}

// The fused epilogue with a packed B, as the eval decoder uses it:
// C = relu(scale * alpha * A op(B)^T + beta * C + bias) and out2 = relu(s2 * C + t2), on
// ragged shapes (N = 40 and 16 leave partial column tiles; K = 4100 would split K without
// the scale), against Eigen in double.
TEST(Gemm, PackedBWithScaleAndSecondOutputMatchesEigen) {
  Context& ctx = testing::device();
  struct Case { int m, n, k; bool tb, relu; float alpha, beta; };
  for (const Case p : {Case{37, 40, 23, true, true, 1, 0}, Case{9, 16, 258, false, false, 0.5f, 1},
                       Case{130, 256, 256, true, false, 1, 1}, Case{5, 33, 4100, true, true, 1, -0.5f}}) {
    const auto z = [](std::int64_t v) { return static_cast<std::size_t>(v); };
    const auto av = testing::random_vector(z(p.m) * p.k, 1), bv = testing::random_vector(z(p.k) * p.n, 2);
    const auto cv = testing::random_vector(z(p.m) * p.n, 3), biasv = testing::random_vector(z(p.n), 4);
    const auto scalev = testing::random_vector(z(p.n), 5, 0.5f, 2.0f), s2v = testing::random_vector(z(p.n), 6);
    const auto t2v = testing::random_vector(z(p.n), 7);
    Tensor a = Tensor::from_host(ctx, {p.m, p.k}, av);
    Tensor b = Tensor::from_host(ctx, p.tb ? Shape{p.n, p.k} : Shape{p.k, p.n}, bv);
    Tensor c = Tensor::from_host(ctx, {p.m, p.n}, cv), out2 = Tensor::zeros(ctx, {p.m, p.n});
    Tensor bias = Tensor::from_host(ctx, {p.n}, biasv), scale = Tensor::from_host(ctx, {p.n}, scalev);
    Tensor s2 = Tensor::from_host(ctx, {p.n}, s2v), t2 = Tensor::from_host(ctx, {p.n}, t2v);
    GemmEpilogue e;
    e.scale = &scale;
    e.bias = &bias;
    e.relu = p.relu;
    e.out2 = &out2;
    e.out2_scale = &s2;
    e.out2_shift = &t2;
    const PackedB packed = gemm_pack_b(ctx, p.tb ? Transpose::Yes : Transpose::No, b);
    gemm(ctx, Transpose::No, p.alpha, a, packed, p.beta, c, e);

    const Mat B = p.tb ? Mat(to_mat(bv, p.n, p.k).transpose()) : to_mat(bv, p.k, p.n);
    Mat C = p.alpha * (to_mat(av, p.m, p.k) * B);
    for (int j = 0; j < p.n; ++j) C.col(j) *= scalev[z(j)];
    C += p.beta * to_mat(cv, p.m, p.n);
    C.rowwise() += to_mat(biasv, 1, p.n).row(0);
    if (p.relu) C = C.cwiseMax(0.0);
    Mat O = C;
    for (int j = 0; j < p.n; ++j) O.col(j) = (O.col(j) * s2v[z(j)]).array() + t2v[z(j)];
    O = O.cwiseMax(0.0);
    const double atol = 2 * gemm_atol(p.k);
    EXPECT_TRUE(testing::all_close(c.to_host(ctx), std::vector<double>(C.data(), C.data() + C.size()), atol,
                                   kGemmRtol)) << p.m << "x" << p.n << "x" << p.k;
    EXPECT_TRUE(testing::all_close(out2.to_host(ctx), std::vector<double>(O.data(), O.data() + O.size()), atol,
                                   kGemmRtol)) << p.m << "x" << p.n << "x" << p.k;
  }
}

TEST(Gemm, RejectsIncompleteEpilogueAndMismatchedPackedB) {
  Context& ctx = testing::device();
  Tensor a = Tensor::zeros(ctx, {4, 8}), b = Tensor::zeros(ctx, {8, 16}), c = Tensor::zeros(ctx, {4, 16});
  Tensor out2 = Tensor::zeros(ctx, {4, 16}), v16 = Tensor::zeros(ctx, {16}), v15 = Tensor::zeros(ctx, {15});
  GemmEpilogue missing;
  missing.out2 = &out2;
  missing.out2_scale = &v16;  // no shift
  EXPECT_THROW(gemm(ctx, Transpose::No, Transpose::No, 1, a, b, 0, c, missing), Error);
  GemmEpilogue short_scale;
  short_scale.scale = &v15;
  EXPECT_THROW(gemm(ctx, Transpose::No, Transpose::No, 1, a, b, 0, c, short_scale), Error);
  const PackedB packed = gemm_pack_b(ctx, Transpose::No, b);
  Tensor a_wrong = Tensor::zeros(ctx, {4, 9});
  EXPECT_THROW(gemm(ctx, Transpose::No, 1, a_wrong, packed, 0, c), Error);
}

// The mask a GEMM writes, computed again on the host from the matrix it wrote.
static std::vector<std::uint32_t> host_mask(const std::vector<float>& v, std::int64_t rows, std::int64_t cols) {
  const std::int64_t words = (cols + 31) / 32, tiles = (rows + 7) / 8;
  std::vector<std::uint32_t> mask(static_cast<std::size_t>(words * tiles), 0u);
  for (std::int64_t r = 0; r < rows; ++r)
    for (std::int64_t c = 0; c < cols; ++c)
      if (v[static_cast<std::size_t>(r * cols + c)] != 0.0f)
        mask[static_cast<std::size_t>((r / 8) * words + c / 32)] |= 1u << (c % 32);
  return mask;
}

// A ReLU output with zero blocks of both kinds: dead columns (bias -100) and a zero row tile
// (rows 8-15 of A are zero and the other columns' bias is 0), the rest about half zeros.
struct SparseProduct {
  Tensor y;
  NonzeroMask mask;
};
static SparseProduct sparse_relu_product(Context& ctx, int m, int n, int k, bool via_out2) {
  const auto z = [](std::int64_t v) { return static_cast<std::size_t>(v); };
  std::vector<float> av = testing::random_vector(z(m) * k, 11);
  for (int r = 8; r < std::min(m, 16); ++r)
    for (int c = 0; c < k; ++c) av[z(r) * k + c] = 0.0f;
  std::vector<float> biasv(z(n), 0.0f);
  for (int c = 0; c < n; c += 3) biasv[z(c)] = -100.0f;
  Tensor a = Tensor::from_host(ctx, {m, k}, av);
  Tensor b = Tensor::from_host(ctx, {n, k}, testing::random_vector(z(n) * k, 12));
  Tensor bias = Tensor::from_host(ctx, {n}, biasv), c = Tensor::zeros(ctx, {m, n}), out2 = Tensor::zeros(ctx, {m, n});
  Tensor ones = Tensor::from_host(ctx, {n}, std::vector<float>(z(n), 1.0f)), zeros = Tensor::zeros(ctx, {n});
  SparseProduct p{via_out2 ? out2 : c, NonzeroMask::for_matrix(ctx, m, n)};
  GemmEpilogue e;
  e.bias = &bias;
  e.relu = !via_out2;
  if (via_out2) {
    e.out2 = &out2;
    e.out2_scale = &ones;
    e.out2_shift = &zeros;
  }
  e.mask = &p.mask;
  gemm(ctx, Transpose::No, 1.0f, a, gemm_pack_b(ctx, Transpose::Yes, b), 0.0f, c, e);
  return p;
}

TEST(Gemm, OutputMaskMarksExactlyTheNonzeroBlocks) {
  Context& ctx = testing::device();
  struct Case { int m, n, k; bool out2; };
  for (const Case p :
       {Case{37, 45, 19, false}, Case{20, 13, 7, true}, Case{64, 256, 33, true}, Case{9, 96, 5, false}}) {
    const SparseProduct r = sparse_relu_product(ctx, p.m, p.n, p.k, p.out2);
    const std::vector<float> y = r.y.to_host(ctx);
    std::vector<std::uint32_t> mask(r.mask.words.size());
    ctx.read(r.mask.words, mask.data());
    const std::vector<std::uint32_t> expected = host_mask(y, p.m, p.n);
    EXPECT_EQ(mask, expected) << p.m << "x" << p.n;
    // Both kinds of zero blocks occur, so the comparison covers set and clear bits.
    EXPECT_EQ(expected[static_cast<std::size_t>(r.mask.words_per_row_tile())], 0u) << "rows 8-15 are zero";
    EXPECT_EQ(expected[0] & 1u, 0u) << "column 0 is dead";
    EXPECT_NE(expected[0], 0u);
  }
}

TEST(Gemm, MaskedProductMatchesEigenAndReadsTheMask) {
  Context& ctx = testing::device();
  const DeviceProfile saved = ctx.profile();
  struct Case { int m, k, n; };
  for (const int pass_rows : {8, 2, 1}) {  // gemm_tiled's passes over K each walk the mask's list
    DeviceProfile profile = saved;
    profile.gemm_pass_rows = pass_rows;
    ctx.set_profile(profile);
    SCOPED_TRACE(::testing::Message() << pass_rows << "-row passes");
    // K past 256 (the mixer's 258): more than one block of listed k.
    for (const Case p : {Case{37, 45, 40}, Case{64, 256, 256}, Case{21, 13, 9}, Case{19, 290, 33}}) {
      const auto z = [](std::int64_t v) { return static_cast<std::size_t>(v); };
      const SparseProduct in = sparse_relu_product(ctx, p.m, p.k, 17, true);
      const auto bv = testing::random_vector(z(p.k) * p.n, 21), biasv = testing::random_vector(z(p.n), 22);
      const auto cv = testing::random_vector(z(p.m) * p.n, 23);
      Tensor b = Tensor::from_host(ctx, {p.k, p.n}, bv), bias = Tensor::from_host(ctx, {p.n}, biasv);
      Tensor c = Tensor::from_host(ctx, {p.m, p.n}, cv);
      const PackedB packed = gemm_pack_b(ctx, Transpose::No, b);
      GemmEpilogue e;
      e.bias = &bias;
      gemm(ctx, Transpose::No, 1.0f, in.y, packed, 1.0f, c, e, &in.mask);
      Mat C = to_mat(in.y.to_host(ctx), p.m, p.k) * to_mat(bv, p.k, p.n) + to_mat(cv, p.m, p.n);
      C.rowwise() += to_mat(biasv, 1, p.n).row(0);
      EXPECT_TRUE(testing::all_close(c.to_host(ctx), std::vector<double>(C.data(), C.data() + C.size()),
                                     gemm_atol(p.k), kGemmRtol)) << p.m << "x" << p.k << "x" << p.n;

      // A mask that says "all zero" leaves only beta * C + bias: the product follows the mask.
      NonzeroMask empty = NonzeroMask::for_matrix(ctx, p.m, p.k);
      const std::vector<std::uint32_t> none(empty.words.size(), 0u);
      ctx.write(empty.words, none.data());
      Tensor c2 = Tensor::from_host(ctx, {p.m, p.n}, cv);
      gemm(ctx, Transpose::No, 1.0f, in.y, packed, 1.0f, c2, e, &empty);
      Mat C2 = to_mat(cv, p.m, p.n);
      C2.rowwise() += to_mat(biasv, 1, p.n).row(0);
      EXPECT_TRUE(testing::all_close(c2.to_host(ctx), std::vector<double>(C2.data(), C2.data() + C2.size()), 1e-6,
                                     1e-6));
    }
  }
  ctx.set_profile(saved);
}

// nonzero_mask on matrices with zero columns, a zero row tile, partial words and partial
// tiles, against the host's mask of the same values.
TEST(Gemm, NonzeroMaskOfAnyMatrixMatchesTheHost) {
  Context& ctx = testing::device();
  for (const auto& [rows, cols] : {std::pair<int, int>{37, 45}, {8, 13}, {64, 256}, {17, 33}}) {
    std::vector<float> v = testing::random_vector(static_cast<std::size_t>(rows) * cols, 31);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        float& x = v[static_cast<std::size_t>(r) * cols + c];
        if (c % 5 == 0 || (r >= 8 && r < 16) || x < 0.0f) x = 0.0f;  // dead columns, a zero tile, ReLU
      }
    const NonzeroMask m = nonzero_mask(ctx, Tensor::from_host(ctx, {rows, cols}, v));
    std::vector<std::uint32_t> got(m.words.size());
    ctx.read(m.words, got.data());
    const std::vector<std::uint32_t> want = host_mask(v, rows, cols);
    EXPECT_EQ(got, want) << rows << "x" << cols;
    EXPECT_NE(want[0], 0u);
  }
}

// A per-row bias (a convolution's, its output channels being the rows) then ReLU, after
// alpha * op(A) op(B) + beta * C: one product tile by tile, one with K split (the bias then
// added by the second pass), both with a partial last row tile.
TEST(Gemm, RowBiasAddsOneValuePerRowBeforeTheReLU) {
  Context& ctx = testing::device();
  for (const auto& [m, n, k] : {std::tuple<int, int, int>{13, 37, 19}, {21, 40, 4100}}) {
    const auto z = [](std::int64_t v) { return static_cast<std::size_t>(v); };
    const auto av = testing::random_vector(z(m) * k, 51), bv = testing::random_vector(z(k) * n, 52);
    const auto cv = testing::random_vector(z(m) * n, 53), rv = testing::random_vector(z(m), 54, -2.0f, 2.0f);
    Tensor a = Tensor::from_host(ctx, {m, k}, av), b = Tensor::from_host(ctx, {k, n}, bv);
    Tensor c = Tensor::from_host(ctx, {m, n}, cv), rows = Tensor::from_host(ctx, {m}, rv);
    GemmEpilogue e;
    e.row_bias = &rows;
    e.relu = true;
    gemm(ctx, Transpose::No, Transpose::No, 0.5f, a, b, 0.25f, c, e);
    Mat C = 0.5 * (to_mat(av, m, k) * to_mat(bv, k, n)) + 0.25 * to_mat(cv, m, n);
    C.colwise() += to_mat(rv, m, 1).col(0);
    C = C.cwiseMax(0.0);
    const std::vector<double> want(C.data(), C.data() + C.size());
    EXPECT_TRUE(testing::all_close(c.to_host(ctx), want, gemm_atol(k), kGemmRtol)) << m << " x " << n << " x " << k;
  }
  Tensor a = Tensor::zeros(ctx, {4, 3}), b = Tensor::zeros(ctx, {3, 5}), c = Tensor::zeros(ctx, {4, 5});
  Tensor wrong = Tensor::zeros(ctx, {5}), cols = Tensor::zeros(ctx, {5}), rows = Tensor::zeros(ctx, {4});
  GemmEpilogue bad;
  bad.row_bias = &wrong;  // N values, not M
  EXPECT_THROW(gemm(ctx, Transpose::No, Transpose::No, 1, a, b, 0, c, bad), Error);
  GemmEpilogue both;
  both.bias = &cols;
  both.row_bias = &rows;
  EXPECT_THROW(gemm(ctx, Transpose::No, Transpose::No, 1, a, b, 0, c, both), Error);
}

// The epilogue is a runtime argument of the kernels: once a product of a variant has run
// (its program, packing and mask kernels built), products of that variant with any epilogue,
// split K's second pass and nonzero_mask build or load no program more.
TEST(Gemm, EveryEpilogueRunsInItsVariantsProgram) {
  Context& ctx = testing::device();
  const int m = 9, n = 40, k = 4100;  // N: packed B; M x N x K: split K where the epilogue allows
  const auto z = [](std::int64_t v) { return static_cast<std::size_t>(v); };
  Tensor a = Tensor::from_host(ctx, {m, k}, testing::random_vector(z(m) * k, 41));
  Tensor b = Tensor::from_host(ctx, {k, n}, testing::random_vector(z(k) * n, 42));
  Tensor c = Tensor::zeros(ctx, {m, n}), out2 = Tensor::zeros(ctx, {m, n});
  Tensor v = Tensor::from_host(ctx, {n}, testing::random_vector(z(n), 43));
  NonzeroMask mask = NonzeroMask::for_matrix(ctx, m, n);
  gemm(ctx, Transpose::No, Transpose::No, 1, a, b, 0, c);
  const ProgramCacheStats before = ctx.programs().stats();

  GemmEpilogue bias_relu, row_bias, scaled, sigmoid, second, masked;
  bias_relu.bias = &v;  // split K
  bias_relu.relu = true;
  Tensor rows = Tensor::from_host(ctx, {m}, testing::random_vector(z(m), 44));
  row_bias.row_bias = &rows;  // split K
  scaled.scale = scaled.bias = &v;
  sigmoid.sigmoid = true;
  second.out2 = &out2;
  second.out2_scale = second.out2_shift = &v;
  masked.relu = true;
  masked.mask = &mask;
  for (const GemmEpilogue& e : {bias_relu, row_bias, scaled, sigmoid, second, masked})
    gemm(ctx, Transpose::No, Transpose::No, 1, a, b, 0.5f, c, e);
  nonzero_mask(ctx, c);
  const ProgramCacheStats after = ctx.programs().stats();
  EXPECT_EQ(after.builds, before.builds) << "an epilogue compiled a program of its own";
  EXPECT_EQ(after.disk_hits, before.disk_hits) << "an epilogue loaded a program of its own";
}

TEST(Gemm, RejectsMasksOfOtherShapes) {
  Context& ctx = testing::device();
  Tensor a = Tensor::zeros(ctx, {16, 8}), b = Tensor::zeros(ctx, {8, 32}), c = Tensor::zeros(ctx, {16, 32});
  const PackedB packed = gemm_pack_b(ctx, Transpose::No, b);
  NonzeroMask wrong_a = NonzeroMask::for_matrix(ctx, 16, 9), wrong_out = NonzeroMask::for_matrix(ctx, 8, 32);
  EXPECT_THROW(gemm(ctx, Transpose::No, 1, a, packed, 0, c, {}, &wrong_a), Error);
  GemmEpilogue e;
  e.mask = &wrong_out;
  EXPECT_THROW(gemm(ctx, Transpose::No, 1, a, packed, 0, c, e), Error);
  EXPECT_THROW(NonzeroMask::for_matrix(ctx, 0, 4), Error);
}

}  // namespace rayonet

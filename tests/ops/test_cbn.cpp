#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <ostream>

#include "core/ops/cbn.hpp"
#include "tests/fast_random.hpp"
#include "tests/reference/cbn.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

using reference::to_double;

struct CbnCase {
  std::int64_t b, t, c;
  bool train, relu;
};

std::string case_name(const CbnCase& p) {
  return std::to_string(p.b) + "x" + std::to_string(p.t) + "x" + std::to_string(p.c) + (p.train ? "_train" : "_eval") +
         (p.relu ? "_relu" : "");
}
void PrintTo(const CbnCase& p, std::ostream* os) { *os << case_name(p); }

// Rays with a channel-dependent offset; gamma around 1 and beta around 0, so that a ReLU
// after CBN cuts about half of the values.
struct CbnInputs {
  std::vector<float> x, gamma, beta, dout;
};
CbnInputs make_inputs(std::int64_t B, std::int64_t T, std::int64_t C, std::uint32_t seed) {
  const auto n = static_cast<std::size_t>(B * T * C), bc = static_cast<std::size_t>(B * C);
  CbnInputs in{testing::random_vector(n, seed, -2.0f, 2.0f), testing::random_vector(bc, seed + 1, 0.5f, 1.5f),
               testing::random_vector(bc, seed + 2, -0.5f, 0.5f), testing::random_vector(n, seed + 3)};
  for (std::size_t k = 0; k < n; ++k) in.x[k] += static_cast<float>(static_cast<std::int64_t>(k) % C % 3);
  return in;
}

// The saved statistics of a train-mode cbn_forward of x.
BatchNormSaved saved_of(Context& ctx, const Tensor& x, const Tensor& gamma, const Tensor& beta) {
  BatchNormState state = BatchNormState::create(ctx, x.dim(1));
  BatchNormSaved saved;
  Tensor out = Tensor::empty(ctx, x.shape());
  cbn_forward(ctx, x, gamma, beta, state, BatchNormMode::Train, true, out, saved);
  return saved;
}

}  // namespace

// The double reference's backward against central differences of its forward, for
// L = sum(w * out), with and without the ReLU, in train and eval mode.
TEST(CbnReference, BackwardMatchesFiniteDifferences) {
  const std::int64_t B = 2, T = 3, C = 2;
  for (const bool train : {true, false}) {
    for (const bool relu : {false, true}) {
      const CbnInputs in = make_inputs(B, T, C, 1);
      const auto x = to_double(in.x), gamma = to_double(in.gamma), beta = to_double(in.beta), w = to_double(in.dout);
      const std::vector<double> rm0{0.3, -0.2}, rv0{1.5, 0.7};
      const auto forward = [&](const std::vector<double>& xv, const std::vector<double>& g,
                               const std::vector<double>& b) {
        auto rm = rm0, rv = rv0;
        return reference::cbn_forward(xv, B, T, C, g, b, relu, rm, rv, train);
      };
      const auto loss = [&](const std::vector<double>& xv, const std::vector<double>& g, const std::vector<double>& b) {
        const auto f = forward(xv, g, b);
        double s = 0;
        for (std::size_t k = 0; k < w.size(); ++k) s += w[k] * f.out[k];
        return s;
      };
      const auto f = forward(x, gamma, beta);
      // Central differences are only valid away from the ReLU's kink.
      for (const double p : f.pre) ASSERT_GT(std::fabs(p), 1e-3);
      const auto back = reference::cbn_backward(w, x, B, T, C, gamma, f, relu, train);
      const double h = 1e-6;
      const auto central = [&](auto perturbed) { return (perturbed(h) - perturbed(-h)) / (2 * h); };
      for (std::size_t k = 0; k < x.size(); ++k) {
        const double num = central([&](double d) {
          auto xp = x;
          xp[k] += d;
          return loss(xp, gamma, beta);
        });
        EXPECT_NEAR(back.dx[k], num, 1e-6 * (1 + std::fabs(num))) << "dx[" << k << "]";
      }
      for (std::size_t j = 0; j < gamma.size(); ++j) {
        const double ng = central([&](double d) {
          auto g = gamma;
          g[j] += d;
          return loss(x, g, beta);
        });
        const double nb = central([&](double d) {
          auto b = beta;
          b[j] += d;
          return loss(x, gamma, b);
        });
        EXPECT_NEAR(back.dgamma[j], ng, 1e-6 * (1 + std::fabs(ng)));
        EXPECT_NEAR(back.dbeta[j], nb, 1e-6 * (1 + std::fabs(nb)));
      }
    }
  }
}

class CbnTest : public ::testing::TestWithParam<CbnCase> {};

TEST_P(CbnTest, ForwardAndBackwardMatchDoubleReference) {
  const CbnCase p = GetParam();
  Context& ctx = testing::device();
  const std::int64_t R = p.b * p.t;
  const CbnInputs in = make_inputs(p.b, p.t, p.c, 10);
  const auto rmv = testing::random_vector(static_cast<std::size_t>(p.c), 20, -0.5f, 0.5f);
  const auto rvv = testing::random_vector(static_cast<std::size_t>(p.c), 21, 0.5f, 2.0f);

  Tensor x = Tensor::from_host(ctx, {R, p.c}, in.x), out = Tensor::empty(ctx, {R, p.c});
  Tensor gamma = Tensor::from_host(ctx, {p.b, p.c}, in.gamma), beta = Tensor::from_host(ctx, {p.b, p.c}, in.beta);
  BatchNormState state = BatchNormState::create(ctx, p.c);
  state.running_mean = Tensor::from_host(ctx, {p.c}, rmv);
  state.running_var = Tensor::from_host(ctx, {p.c}, rvv);
  BatchNormSaved saved;
  const BatchNormMode mode = p.train ? BatchNormMode::Train : BatchNormMode::Eval;
  cbn_forward(ctx, x, gamma, beta, state, mode, p.relu, out, saved);

  auto rm = to_double(rmv), rv = to_double(rvv);
  const auto want = reference::cbn_forward(to_double(in.x), p.b, p.t, p.c, to_double(in.gamma), to_double(in.beta),
                                           p.relu, rm, rv, p.train);
  EXPECT_TRUE(testing::all_close(out.to_host(ctx), want.out, 1e-5, 2e-5));
  EXPECT_TRUE(testing::all_close(state.running_mean.to_host(ctx), rm, 1e-6, 2e-6));
  EXPECT_TRUE(testing::all_close(state.running_var.to_host(ctx), rv, 1e-6, 2e-6));
  EXPECT_EQ(state.num_batches_tracked, p.train ? 1 : 0);

  Tensor dout = Tensor::from_host(ctx, {R, p.c}, in.dout), dx = Tensor::empty(ctx, {R, p.c});
  Tensor dgamma = Tensor::empty(ctx, {p.b, p.c}), dbeta = Tensor::empty(ctx, {p.b, p.c});
  cbn_backward(ctx, dout, x, gamma, beta, saved, p.relu, dx, dgamma, dbeta);
  const auto wantb = reference::cbn_backward(to_double(in.dout), to_double(in.x), p.b, p.t, p.c, to_double(in.gamma),
                                             want, p.relu, p.train);
  // dgamma and dbeta sum T values of size ~1 per image.
  const double tol = 1e-6 * static_cast<double>(p.t);
  EXPECT_TRUE(testing::all_close(dx.to_host(ctx), wantb.dx, 5e-5, 5e-5));
  EXPECT_TRUE(testing::all_close(dgamma.to_host(ctx), wantb.dgamma, tol, 1e-4));
  EXPECT_TRUE(testing::all_close(dbeta.to_host(ctx), wantb.dbeta, tol, 1e-4));

  // add_to_dx: the same gradient added to what dx held (a residual stream's gradient).
  const auto stream = testing::random_vector(static_cast<std::size_t>(R * p.c), 22);
  Tensor sum = Tensor::from_host(ctx, {R, p.c}, stream);
  cbn_backward(ctx, dout, x, gamma, beta, saved, p.relu, sum, dgamma, dbeta, true);
  std::vector<double> want_sum = wantb.dx;
  for (std::size_t i = 0; i < want_sum.size(); ++i) want_sum[i] += stream[i];
  EXPECT_TRUE(testing::all_close(sum.to_host(ctx), want_sum, 5e-5, 5e-5));
}

INSTANTIATE_TEST_SUITE_P(AwkwardSizes, CbnTest,
                         ::testing::Values(CbnCase{1, 3, 1, true, false}, CbnCase{3, 7, 7, true, true},
                                           CbnCase{3, 11, 33, false, true}, CbnCase{2, 257, 256, true, true},
                                           CbnCase{3, 33, 256, true, false}, CbnCase{3, 1, 256, true, true},
                                           CbnCase{1, 1, 7, false, false}, CbnCase{1, 1, 7, false, true},
                                           CbnCase{3, 300, 9, false, false}),
                         [](const ::testing::TestParamInfo<CbnCase>& param_info) {
                           return case_name(param_info.param);
                         });

// The decoder's shape in training: 64 images x 1024 rays x 256 channels, CBN + ReLU.
TEST(Cbn, DecoderBatchIsBitwiseDeterministic) {
  Context& ctx = testing::device();
  const std::int64_t B = 64, T = 1024, C = 256, R = B * T;
  const auto n = static_cast<std::size_t>(R * C);
  Tensor x = Tensor::from_host(ctx, {R, C}, testing::fast_random_vector(n, 30, -1.0f, 2.0f));
  Tensor dout = Tensor::from_host(ctx, {R, C}, testing::fast_random_vector(n, 31));
  Tensor gamma =
      Tensor::from_host(ctx, {B, C}, testing::random_vector(static_cast<std::size_t>(B * C), 32, 0.5f, 1.5f));
  Tensor beta = Tensor::from_host(ctx, {B, C}, testing::random_vector(static_cast<std::size_t>(B * C), 33));
  Tensor out = Tensor::empty(ctx, {R, C}), dx = Tensor::empty(ctx, {R, C});
  Tensor dgamma = Tensor::empty(ctx, {B, C}), dbeta = Tensor::empty(ctx, {B, C});
  std::vector<float> first[4];
  for (int run = 0; run < 2; ++run) {
    BatchNormState state = BatchNormState::create(ctx, C);
    BatchNormSaved saved;
    cbn_forward(ctx, x, gamma, beta, state, BatchNormMode::Train, true, out, saved);
    cbn_backward(ctx, dout, x, gamma, beta, saved, true, dx, dgamma, dbeta);
    const std::vector<float> got[4] = {out.to_host(ctx), dx.to_host(ctx), dgamma.to_host(ctx), dbeta.to_host(ctx)};
    for (int k = 0; k < 4; ++k) {
      if (run == 0)
        first[k] = got[k];
      else
        EXPECT_EQ(got[k], first[k]) << "output " << k << " differs";
    }
  }
}

// cbn_apply with forward's saved statistics gives forward's output bitwise (the decoder
// recomputes its CBN activations in backward from it), in both modes.
TEST(Cbn, ApplyReproducesForwardBitwise) {
  Context& ctx = testing::device();
  const std::int64_t B = 3, T = 70, C = 37, R = B * T;
  const CbnInputs in = make_inputs(B, T, C, 40);
  Tensor x = Tensor::from_host(ctx, {R, C}, in.x), out = Tensor::empty(ctx, {R, C}), again = Tensor::empty(ctx, {R, C});
  Tensor gamma = Tensor::from_host(ctx, {B, C}, in.gamma), beta = Tensor::from_host(ctx, {B, C}, in.beta);
  for (const auto mode : {BatchNormMode::Train, BatchNormMode::Eval}) {
    for (const bool relu : {false, true}) {
      BatchNormState state = BatchNormState::create(ctx, C);
      BatchNormSaved saved;
      cbn_forward(ctx, x, gamma, beta, state, mode, relu, out, saved);
      cbn_apply(ctx, x, gamma, beta, saved, relu, again);
      EXPECT_EQ(again.to_host(ctx), out.to_host(ctx));
    }
  }
  BatchNormSaved other;
  BatchNormState state = BatchNormState::create(ctx, C + 1);
  Tensor wide = Tensor::zeros(ctx, {R, C + 1}), gw = Tensor::zeros(ctx, {B, C + 1});
  cbn_forward(ctx, wide, gw, gw, state, BatchNormMode::Eval, true, wide, other);
  EXPECT_THROW(cbn_apply(ctx, x, gamma, beta, other, true, again), Error);  // statistics of another width
  EXPECT_THROW(cbn_apply(ctx, x, gamma, beta, saved_of(ctx, x, gamma, beta), true, again, MatrixLayout::GemmPanels),
               Error);  // 37 channels are no whole panels
}

// The GEMM-panels layout holds the same values as the rows, where a product's op(B) panels
// keep them (gemm_panel_layout), and a weight gradient read from it equals the one from rows.
TEST(Cbn, ApplyIntoGemmPanels) {
  Context& ctx = testing::device();
  const std::int64_t B = 3, T = 45, C = 96, R = B * T;
  const CbnInputs in = make_inputs(B, T, C, 41);
  Tensor x = Tensor::from_host(ctx, {R, C}, in.x), rows = Tensor::empty(ctx, {R, C}), panels = Tensor::empty(ctx, {R, C});
  Tensor gamma = Tensor::from_host(ctx, {B, C}, in.gamma), beta = Tensor::from_host(ctx, {B, C}, in.beta);
  const BatchNormSaved saved = saved_of(ctx, x, gamma, beta);
  cbn_apply(ctx, x, gamma, beta, saved, true, rows);
  cbn_apply(ctx, x, gamma, beta, saved, true, panels, MatrixLayout::GemmPanels);
  const PanelLayout l = gemm_panel_layout(R, C);
  ASSERT_EQ(l.floats(), R * C);
  const std::vector<float> r = rows.to_host(ctx), p = panels.to_host(ctx);
  std::vector<float> p_as_rows(r.size());
  for (std::int64_t i = 0; i < R; ++i)
    for (std::int64_t c = 0; c < C; ++c)
      p_as_rows[static_cast<std::size_t>(i * C + c)] =
          p[static_cast<std::size_t>((c / l.width) * l.panel_stride + i * l.width + c % l.width)];
  EXPECT_EQ(p_as_rows, r);

  // dW = dy^T a, from the rows (packed by the product) and from the panels as they are.
  const std::int64_t out = 40;
  Tensor dy = Tensor::from_host(ctx, {R, out}, testing::random_vector(static_cast<std::size_t>(R * out), 42));
  Tensor from_rows = Tensor::empty(ctx, {out, C}), from_panels = Tensor::empty(ctx, {out, C});
  gemm(ctx, Transpose::Yes, Transpose::No, 1.0f, dy, rows, 0.0f, from_rows);
  GemmShape s;
  s.trans_a = Transpose::Yes;
  s.m = out;
  s.n = C;
  s.k = R;
  gemm_strided_batched_panels(ctx, s, {&dy.buffer(), 0, out}, 0, panels.buffer(), 0, 0, {&from_panels.buffer(), 0, C},
                              0, 1);
  EXPECT_EQ(from_panels.to_host(ctx), from_rows.to_host(ctx));
}

TEST(Cbn, RejectsBadArgumentsBeforeEnqueueing) {
  Context& ctx = testing::device();
  Tensor x = Tensor::zeros(ctx, {6, 4}), out = Tensor::zeros(ctx, {6, 4}), g = Tensor::zeros(ctx, {2, 4});
  Tensor g4 = Tensor::zeros(ctx, {4, 4}), g_wide = Tensor::zeros(ctx, {2, 5}), g_flat = Tensor::zeros(ctx, {8});
  BatchNormState state = BatchNormState::create(ctx, 4);
  BatchNormSaved saved;
  const auto train = BatchNormMode::Train;
  EXPECT_THROW(cbn_forward(ctx, x, g4, g4, state, train, true, out, saved), Error);          // 6 rays into 4 images
  EXPECT_THROW(cbn_forward(ctx, x, g_wide, g_wide, state, train, true, out, saved), Error);  // channels differ
  EXPECT_THROW(cbn_forward(ctx, x, g, g_wide, state, train, true, out, saved), Error);       // beta differs
  EXPECT_THROW(cbn_forward(ctx, x, g_flat, g_flat, state, train, true, out, saved), Error);  // gamma not [B, C]
  Tensor out_t = Tensor::zeros(ctx, {4, 6});
  EXPECT_THROW(cbn_forward(ctx, x, g, g, state, train, true, out_t, saved), Error);
  Tensor x1 = Tensor::zeros(ctx, {1, 4}), g1 = Tensor::zeros(ctx, {1, 4}), empty = Tensor::zeros(ctx, {0, 4});
  EXPECT_THROW(cbn_forward(ctx, x1, g1, g1, state, train, true, x1, saved), Error);  // one ray: no batch variance
  EXPECT_THROW(cbn_forward(ctx, empty, g1, g1, state, BatchNormMode::Eval, true, empty, saved), Error);
  BatchNormState state5 = BatchNormState::create(ctx, 5);
  EXPECT_THROW(cbn_forward(ctx, x, g, g, state5, train, true, out, saved), Error);
  EXPECT_EQ(state.num_batches_tracked, 0);

  cbn_forward(ctx, x, g, g, state, train, true, out, saved);
  Tensor dx = Tensor::zeros(ctx, {6, 4}), dg = Tensor::zeros(ctx, {2, 4}), db = Tensor::zeros(ctx, {2, 4});
  EXPECT_THROW(cbn_backward(ctx, out_t, x, g, g, saved, true, dx, dg, db), Error);    // dout shape
  EXPECT_THROW(cbn_backward(ctx, out, x, g, g, saved, true, dx, g4, db), Error);      // dgamma shape
  EXPECT_THROW(cbn_backward(ctx, out, x, g, g, saved, true, dx, dg, g_wide), Error);  // dbeta shape
  Tensor x8 = Tensor::zeros(ctx, {8, 4});
  EXPECT_THROW(cbn_backward(ctx, x8, x8, g, g, saved, true, x8, dg, db), Error);  // saved from another batch
}

// Steady-state throughput of CBN + ReLU on the decoder's 65536 x 256 ray batch; run with
// --gtest_also_run_disabled_tests.
TEST(Cbn, DISABLED_Throughput) {
  Context& ctx = testing::device();
  const std::int64_t B = 64, T = 1024, C = 256, R = B * T;
  const auto n = static_cast<std::size_t>(R * C);
  Tensor x = Tensor::from_host(ctx, {R, C}, testing::fast_random_vector(n, 60)), out = Tensor::empty(ctx, {R, C});
  Tensor dout = Tensor::from_host(ctx, {R, C}, testing::fast_random_vector(n, 61)), dx = Tensor::empty(ctx, {R, C});
  Tensor gamma = Tensor::from_host(ctx, {B, C}, testing::random_vector(static_cast<std::size_t>(B * C), 62));
  Tensor beta = Tensor::from_host(ctx, {B, C}, testing::random_vector(static_cast<std::size_t>(B * C), 63));
  Tensor dgamma = Tensor::empty(ctx, {B, C}), dbeta = Tensor::empty(ctx, {B, C});
  BatchNormState state = BatchNormState::create(ctx, C);
  BatchNormSaved saved;
  const auto time = [&](const char* name, double bytes, const std::function<void()>& fn) {
    fn();
    ctx.finish();
    const int reps = 5;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < reps; ++i) fn();
    ctx.finish();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
    std::printf("%s 65536x256: %.2f ms, %.2f GB/s of compulsory traffic\n", name, s * 1e3, bytes / s / 1e9);
  };
  const double mb = static_cast<double>(n) * 4;
  time("clEnqueueCopyBuffer (for scale)", 2 * mb, [&] { ctx.copy(x.buffer(), out.buffer()); });
  time("cbn_forward train relu", 3 * mb,
       [&] { cbn_forward(ctx, x, gamma, beta, state, BatchNormMode::Train, true, out, saved); });
  time("cbn_forward eval relu", 2 * mb,
       [&] { cbn_forward(ctx, x, gamma, beta, state, BatchNormMode::Eval, true, out, saved); });
  cbn_forward(ctx, x, gamma, beta, state, BatchNormMode::Train, true, out, saved);
  time("cbn_backward train relu", 5 * mb,
       [&] { cbn_backward(ctx, dout, x, gamma, beta, saved, true, dx, dgamma, dbeta); });
}

}  // namespace rayonet

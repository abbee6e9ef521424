#include <chrono>
#include <cstdio>
#include <functional>
#include <ostream>

#include "core/ops/batchnorm.hpp"
#include "core/ops/cbn.hpp"
#include "tests/fast_random.hpp"
#include "tests/reference/batchnorm.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

using reference::BnLayout;
using reference::to_double;

struct BnCase {
  bool nchw;
  std::int64_t n, c, h, w;  // rows layout: [n, c]
  bool affine, train;
};

BnLayout layout_of(const BnCase& p) { return {p.n, p.c, p.nchw ? p.h * p.w : 1}; }
Shape shape_of(const BnCase& p) { return p.nchw ? Shape{p.n, p.c, p.h, p.w} : Shape{p.n, p.c}; }

std::string case_name(const BnCase& p) {
  std::string s = p.nchw ? "2d_" + std::to_string(p.n) + "x" + std::to_string(p.c) + "x" + std::to_string(p.h) + "x" +
                               std::to_string(p.w)
                         : "1d_" + std::to_string(p.n) + "x" + std::to_string(p.c);
  return s + (p.affine ? "_affine" : "_plain") + (p.train ? "_train" : "_eval");
}
void PrintTo(const BnCase& p, std::ostream* os) { *os << case_name(p); }

// Inputs with a channel-dependent offset, so that mean and variance differ per channel.
std::vector<float> make_input(const BnLayout& l, std::uint32_t seed) {
  auto v = testing::random_vector(static_cast<std::size_t>(l.outer * l.channels * l.inner), seed, -2.0f, 2.0f);
  for (std::int64_t o = 0; o < l.outer; ++o)
    for (std::int64_t c = 0; c < l.channels; ++c)
      for (std::int64_t i = 0; i < l.inner; ++i) v[l.index(o, c, i)] += static_cast<float>(c % 5) - 2.0f;
  return v;
}

// BatchNorm1d on [R, C] rows runs in the network as the decoder's CBN (core/ops/cbn.hpp), so
// that is what the 1d cases run: CBN over one image, whose gamma and beta rows are the
// layer's (ones and zeros where it has none), without the ReLU.
Tensor cbn_row(Context& ctx, const Tensor* v, float absent, std::int64_t channels) {
  if (v) return v->view({1, channels});
  Tensor row = Tensor::empty(ctx, {1, channels});
  ctx.fill(row.buffer(), absent);
  return row;
}

void batchnorm1d_forward(Context& ctx, const Tensor& x, const Tensor* gamma, const Tensor* beta, BatchNormState& state,
                         BatchNormMode mode, Tensor& out, BatchNormSaved& saved) {
  const std::int64_t C = x.dim(1);
  cbn_forward(ctx, x, cbn_row(ctx, gamma, 1.0f, C), cbn_row(ctx, beta, 0.0f, C), state, mode, false, out, saved);
}

// dgamma and dbeta are written where given.
void batchnorm1d_backward(Context& ctx, const Tensor& dout, const Tensor& x, const Tensor* gamma,
                          const BatchNormSaved& saved, Tensor& dx, Tensor* dgamma, Tensor* dbeta) {
  const std::int64_t C = x.dim(1);
  const Tensor g = cbn_row(ctx, gamma, 1.0f, C), b = cbn_row(ctx, nullptr, 0.0f, C);
  Tensor dg = dgamma ? dgamma->view({1, C}) : Tensor::empty(ctx, {1, C});
  Tensor db = dbeta ? dbeta->view({1, C}) : Tensor::empty(ctx, {1, C});
  cbn_backward(ctx, dout, x, g, b, saved, false, dx, dg, db);
}

void forward(Context& ctx, const BnCase& p, const Tensor& x, const Tensor* gamma, const Tensor* beta,
             BatchNormState& state, Tensor& out, BatchNormSaved& saved) {
  const BatchNormMode mode = p.train ? BatchNormMode::Train : BatchNormMode::Eval;
  if (p.nchw)
    batchnorm2d_forward(ctx, x, gamma, beta, state, mode, out, saved);
  else
    batchnorm1d_forward(ctx, x, gamma, beta, state, mode, out, saved);
}

void backward(Context& ctx, const BnCase& p, const Tensor& dout, const Tensor& x, const Tensor* gamma,
              const BatchNormSaved& saved, Tensor& dx, Tensor* dgamma, Tensor* dbeta) {
  if (p.nchw)
    batchnorm2d_backward(ctx, dout, x, gamma, saved, dx, dgamma, dbeta);
  else
    batchnorm1d_backward(ctx, dout, x, gamma, saved, dx, dgamma, dbeta);
}

}  // namespace

// The double reference's backward against central differences of its own forward, for
// L = sum(w * out): train mode (the batch statistics depend on x) and eval mode, 2d and 1d.
TEST(BatchNormReference, BackwardMatchesFiniteDifferences) {
  for (const BnLayout l : {BnLayout{3, 2, 4}, BnLayout{5, 3, 1}}) {
    for (const bool train : {true, false}) {
      const std::size_t n = static_cast<std::size_t>(l.outer * l.channels * l.inner);
      const auto x = to_double(make_input(l, 1));
      const auto w = to_double(testing::random_vector(n, 2));
      const auto gamma = to_double(testing::random_vector(static_cast<std::size_t>(l.channels), 3, 0.5f, 1.5f));
      const auto beta = to_double(testing::random_vector(static_cast<std::size_t>(l.channels), 4));
      const std::vector<double> rm0(static_cast<std::size_t>(l.channels), 0.2),
          rv0(static_cast<std::size_t>(l.channels), 1.7);
      const auto loss = [&](const std::vector<double>& xv, const std::vector<double>& g, const std::vector<double>& b) {
        auto rm = rm0, rv = rv0;
        const auto f = reference::batchnorm_forward(xv, l, g, b, rm, rv, train);
        double s = 0;
        for (std::size_t k = 0; k < n; ++k) s += w[k] * f.out[k];
        return s;
      };
      auto rm = rm0, rv = rv0;
      const auto f = reference::batchnorm_forward(x, l, gamma, beta, rm, rv, train);
      const auto b = reference::batchnorm_backward(w, x, l, gamma, f.mean, f.inv_std, train);
      const double h = 1e-5;
      const auto central = [&](auto perturbed) { return (perturbed(h) - perturbed(-h)) / (2 * h); };
      for (std::size_t k = 0; k < n; ++k) {
        const double num = central([&](double d) {
          auto xp = x;
          xp[k] += d;
          return loss(xp, gamma, beta);
        });
        EXPECT_NEAR(b.dx[k], num, 1e-6 * (1 + std::fabs(num))) << "dx[" << k << "] train " << train;
      }
      for (std::size_t c = 0; c < gamma.size(); ++c) {
        const double ng = central([&](double d) {
          auto g = gamma;
          g[c] += d;
          return loss(x, g, beta);
        });
        const double nb = central([&](double d) {
          auto bb = beta;
          bb[c] += d;
          return loss(x, gamma, bb);
        });
        EXPECT_NEAR(b.dgamma[c], ng, 1e-6 * (1 + std::fabs(ng)));
        EXPECT_NEAR(b.dbeta[c], nb, 1e-6 * (1 + std::fabs(nb)));
      }
    }
  }
}

class BatchNormTest : public ::testing::TestWithParam<BnCase> {};

// fp32 statistics over up to a few thousand values of size ~3 are good to ~1e-6 relative;
// the outputs are O(1) after normalisation, the parameter gradients sums over count values.
// Worst errors seen on PoCL: out 4e-6, inv_std 2e-6 relative, dx 1e-5, dgamma 2e-5 (257 rows);
// the bounds leave about 5x.
TEST_P(BatchNormTest, ForwardAndBackwardMatchDoubleReference) {
  const BnCase p = GetParam();
  Context& ctx = testing::device();
  const BnLayout l = layout_of(p);
  const std::size_t n = static_cast<std::size_t>(l.outer * l.channels * l.inner);
  const std::size_t C = static_cast<std::size_t>(p.c);
  const auto xv = make_input(l, 5), doutv = testing::random_vector(n, 6);
  const auto gv = testing::random_vector(C, 7, 0.5f, 1.5f), bv = testing::random_vector(C, 8);
  const auto rmv = testing::random_vector(C, 9, -0.5f, 0.5f), rvv = testing::random_vector(C, 10, 0.5f, 2.0f);

  Tensor x = Tensor::from_host(ctx, shape_of(p), xv), out = Tensor::empty(ctx, shape_of(p));
  Tensor gamma = Tensor::from_host(ctx, {p.c}, gv), beta = Tensor::from_host(ctx, {p.c}, bv);
  BatchNormState state = BatchNormState::create(ctx, p.c);
  state.running_mean = Tensor::from_host(ctx, {p.c}, rmv);
  state.running_var = Tensor::from_host(ctx, {p.c}, rvv);
  BatchNormSaved saved;
  forward(ctx, p, x, p.affine ? &gamma : nullptr, p.affine ? &beta : nullptr, state, out, saved);

  auto rm = to_double(rmv), rv = to_double(rvv);
  const std::vector<double> g = p.affine ? to_double(gv) : std::vector<double>{};
  const std::vector<double> b = p.affine ? to_double(bv) : std::vector<double>{};
  const auto want = reference::batchnorm_forward(to_double(xv), l, g, b, rm, rv, p.train);
  EXPECT_TRUE(testing::all_close(out.to_host(ctx), want.out, 1e-5, 2e-5));
  EXPECT_TRUE(testing::all_close(saved.mean.to_host(ctx), want.mean, 2e-6, 1e-5));
  EXPECT_TRUE(testing::all_close(saved.inv_std.to_host(ctx), want.inv_std, 0, 1e-5));
  EXPECT_TRUE(testing::all_close(state.running_mean.to_host(ctx), rm, 1e-6, 2e-6));
  EXPECT_TRUE(testing::all_close(state.running_var.to_host(ctx), rv, 1e-6, 2e-6));
  EXPECT_EQ(state.num_batches_tracked, p.train ? 1 : 0);

  Tensor dout = Tensor::from_host(ctx, shape_of(p), doutv), dx = Tensor::empty(ctx, shape_of(p));
  Tensor dgamma = Tensor::empty(ctx, {p.c}), dbeta = Tensor::empty(ctx, {p.c});
  backward(ctx, p, dout, x, p.affine ? &gamma : nullptr, saved, dx, p.affine ? &dgamma : nullptr,
           p.affine ? &dbeta : nullptr);
  const auto wantb =
      reference::batchnorm_backward(to_double(doutv), to_double(xv), l, g, want.mean, want.inv_std, p.train);
  EXPECT_TRUE(testing::all_close(dx.to_host(ctx), wantb.dx, 5e-5, 5e-5));
  if (p.affine) {
    const double tol = 1e-6 * static_cast<double>(l.count());
    EXPECT_TRUE(testing::all_close(dgamma.to_host(ctx), wantb.dgamma, tol, 1e-4));
    EXPECT_TRUE(testing::all_close(dbeta.to_host(ctx), wantb.dbeta, tol, 1e-4));
  }
}

INSTANTIATE_TEST_SUITE_P(
    AwkwardSizes, BatchNormTest,
    ::testing::Values(BnCase{false, 3, 1, 0, 0, true, true}, BnCase{false, 7, 7, 0, 0, false, true},
                      BnCase{false, 2, 33, 0, 0, true, true}, BnCase{false, 33, 33, 0, 0, true, false},
                      BnCase{false, 257, 256, 0, 0, true, true}, BnCase{false, 257, 256, 0, 0, false, false},
                      BnCase{false, 1, 7, 0, 0, true, false}, BnCase{true, 3, 7, 5, 5, true, true},
                      BnCase{true, 3, 1, 10, 13, false, true}, BnCase{true, 3, 33, 4, 4, true, false},
                      BnCase{true, 1, 7, 1, 1, true, false}, BnCase{true, 2, 3, 9, 70, true, true},
                      BnCase{true, 3, 256, 1, 1, false, true}, BnCase{true, 1, 2, 1, 2, true, true},
                      // planes of several work-groups' runs (4096 floats on the CPU), ending mid-vector
                      BnCase{true, 2, 3, 67, 131, true, true}),
    [](const ::testing::TestParamInfo<BnCase>& param_info) { return case_name(param_info.param); });

// BatchNorm2d's epilogue, as a ResNet block's end uses it: relu(bn(x) + residual), in train
// and eval mode, against the double reference's normalised values plus the residual.
TEST(BatchNorm, EpilogueAddsTheResidualThenTheReLU) {
  Context& ctx = testing::device();
  for (const BnCase& p : {BnCase{true, 3, 7, 5, 5, true, true}, BnCase{true, 2, 3, 9, 70, true, false},
                          BnCase{true, 1, 33, 4, 4, true, true}}) {
    const BnLayout l = layout_of(p);
    const std::size_t n = static_cast<std::size_t>(l.outer * l.channels * l.inner), C = static_cast<std::size_t>(p.c);
    const auto xv = make_input(l, 21), rv = testing::random_vector(n, 22, -2.0f, 2.0f);
    const auto gv = testing::random_vector(C, 23, 0.5f, 1.5f), bv = testing::random_vector(C, 24);
    Tensor x = Tensor::from_host(ctx, shape_of(p), xv), residual = Tensor::from_host(ctx, shape_of(p), rv);
    Tensor gamma = Tensor::from_host(ctx, {p.c}, gv), beta = Tensor::from_host(ctx, {p.c}, bv);
    Tensor out = Tensor::empty(ctx, shape_of(p));
    BatchNormState state = BatchNormState::create(ctx, p.c);
    BatchNormSaved saved;
    batchnorm2d_forward(ctx, x, &gamma, &beta, state, p.train ? BatchNormMode::Train : BatchNormMode::Eval, out,
                        saved, {&residual, true});
    std::vector<double> rm(C, 0.0), var(C, 1.0);
    auto want = reference::batchnorm_forward(to_double(xv), l, to_double(gv), to_double(bv), rm, var, p.train).out;
    std::size_t zeros = 0;
    for (std::size_t i = 0; i < n; ++i) {
      want[i] = std::max(0.0, want[i] + rv[i]);
      zeros += want[i] == 0.0;
    }
    EXPECT_GT(zeros, 0u);  // the ReLU acted
    EXPECT_LT(zeros, n);
    EXPECT_TRUE(testing::all_close(out.to_host(ctx), want, 1e-5, 2e-5)) << case_name(p);
  }
}

// Two train steps then eval: running statistics follow PyTorch's update each step, and eval
// mode normalises with them.
TEST(BatchNorm, RunningStatisticsOverSeveralSteps) {
  Context& ctx = testing::device();
  const BnLayout l{9, 5, 1};
  BatchNormState state = BatchNormState::create(ctx, 5);
  std::vector<double> rm(5, 0.0), rv(5, 1.0);
  const std::vector<double> none;
  BatchNormSaved saved;
  for (std::uint32_t step = 0; step < 2; ++step) {
    const auto xv = make_input(l, 20 + step);
    Tensor x = Tensor::from_host(ctx, {9, 5}, xv), out = Tensor::empty(ctx, {9, 5});
    batchnorm1d_forward(ctx, x, nullptr, nullptr, state, BatchNormMode::Train, out, saved);
    reference::batchnorm_forward(to_double(xv), l, none, none, rm, rv, true);
  }
  EXPECT_EQ(state.num_batches_tracked, 2);
  EXPECT_TRUE(testing::all_close(state.running_mean.to_host(ctx), rm, 1e-6, 2e-6));
  EXPECT_TRUE(testing::all_close(state.running_var.to_host(ctx), rv, 1e-6, 2e-6));

  const auto xv = make_input(l, 30);
  Tensor x = Tensor::from_host(ctx, {9, 5}, xv), out = Tensor::empty(ctx, {9, 5});
  batchnorm1d_forward(ctx, x, nullptr, nullptr, state, BatchNormMode::Eval, out, saved);
  const auto want = reference::batchnorm_forward(to_double(xv), l, none, none, rm, rv, false);
  EXPECT_TRUE(testing::all_close(out.to_host(ctx), want.out, 1e-5, 2e-5));
  EXPECT_EQ(state.num_batches_tracked, 2);
}

// The sync a layer holds stands for N processes that all hold this batch: the sums over them
// are N times this process's.
class ReplicatedBatchSync final : public BatchNormSync {
 public:
  explicit ReplicatedBatchSync(int processes) : processes_(processes) {}
  void allreduce_sum(double* values, std::size_t n) override {
    for (std::size_t i = 0; i < n; ++i) values[i] *= processes_;
    ++calls;
  }
  int calls = 0;

 private:
  int processes_;
};

// The sync is the layer's own (BatchNormState::sync), not the process's: in one process, a
// layer holding one takes its statistics over the 3 processes (the same mean and variance,
// the running variance's unbiased factor over 3n values, the same dx), while a layer beside
// it without one keeps its own batch's.
TEST(BatchNorm, SyncIsHeldByTheLayer) {
  Context& ctx = testing::device();
  const BnLayout l{9, 5, 1};
  const auto xv = make_input(l, 50);
  const Tensor x = Tensor::from_host(ctx, {9, 5}, xv);
  const Tensor dout = Tensor::from_host(ctx, {9, 5}, testing::random_vector(45, 51));
  ReplicatedBatchSync sync(3);
  BatchNormState synced = BatchNormState::create(ctx, 5), alone = BatchNormState::create(ctx, 5);
  synced.sync = &sync;
  BatchNormSaved saved_synced, saved_alone;
  Tensor out_synced = Tensor::empty(ctx, {9, 5}), out_alone = Tensor::empty(ctx, {9, 5});
  Tensor dx_synced = Tensor::empty(ctx, {9, 5}), dx_alone = Tensor::empty(ctx, {9, 5});
  batchnorm1d_forward(ctx, x, nullptr, nullptr, synced, BatchNormMode::Train, out_synced, saved_synced);
  batchnorm1d_forward(ctx, x, nullptr, nullptr, alone, BatchNormMode::Train, out_alone, saved_alone);
  batchnorm1d_backward(ctx, dout, x, nullptr, saved_synced, dx_synced, nullptr, nullptr);
  batchnorm1d_backward(ctx, dout, x, nullptr, saved_alone, dx_alone, nullptr, nullptr);
  EXPECT_EQ(sync.calls, 2);  // the statistics in forward, the statistics path of dx in backward
  EXPECT_EQ(saved_synced.global_count, 27);
  EXPECT_EQ(saved_alone.global_count, 0);

  std::vector<double> rm(5, 0.0), rv(5, 1.0);
  const std::vector<double> none;
  reference::batchnorm_forward(to_double(xv), l, none, none, rm, rv, true);
  EXPECT_TRUE(testing::all_close(alone.running_var.to_host(ctx), rv, 1e-6, 2e-6));
  std::vector<double> rv_over_3(5);  // the biased batch variance, unbiased over 27 values
  for (std::size_t c = 0; c < 5; ++c) rv_over_3[c] = 0.9 + (rv[c] - 0.9) * (8.0 / 9.0) * (27.0 / 26.0);
  EXPECT_TRUE(testing::all_close(synced.running_var.to_host(ctx), rv_over_3, 1e-6, 2e-6));
  EXPECT_TRUE(testing::all_close(synced.running_mean.to_host(ctx), rm, 1e-6, 2e-6));
  EXPECT_TRUE(testing::all_close(out_synced.to_host(ctx), to_double(out_alone.to_host(ctx)), 1e-5, 2e-5));
  EXPECT_TRUE(testing::all_close(dx_synced.to_host(ctx), to_double(dx_alone.to_host(ctx)), 1e-5, 2e-5));
}

// BatchNorm1d on the decoder's ray batch (65536 x 256) and BatchNorm2d on an NCHW map:
// forward and backward give bitwise-identical results on repeated runs.
TEST(BatchNorm, LargeBatchesAreBitwiseDeterministic) {
  Context& ctx = testing::device();
  for (const Shape& shape : {Shape{65536, 256}, Shape{4, 32, 56, 56}}) {
    const std::size_t n = static_cast<std::size_t>(shape_numel(shape));
    const std::int64_t C = shape[1];
    Tensor x = Tensor::from_host(ctx, shape, testing::fast_random_vector(n, 40, -1.0f, 3.0f));
    Tensor dout = Tensor::from_host(ctx, shape, testing::fast_random_vector(n, 41));
    Tensor gamma = Tensor::from_host(ctx, {C}, testing::random_vector(static_cast<std::size_t>(C), 42));
    Tensor beta = Tensor::from_host(ctx, {C}, testing::random_vector(static_cast<std::size_t>(C), 43));
    const ChannelLayout l = shape.size() == 4 ? nchw_layout(x) : rows_layout(x);
    Tensor out = Tensor::empty(ctx, shape), dx = Tensor::empty(ctx, shape);
    Tensor dgamma = Tensor::empty(ctx, {C}), dbeta = Tensor::empty(ctx, {C});
    std::vector<float> first[4];
    for (int run = 0; run < 2; ++run) {
      BatchNormState state = BatchNormState::create(ctx, C);
      BatchNormSaved saved;
      batchnorm_forward(ctx, x, l, &gamma, &beta, state, BatchNormMode::Train, out, saved);
      batchnorm_backward(ctx, dout, x, l, &gamma, saved, dx, &dgamma, &dbeta);
      const std::vector<float> got[4] = {out.to_host(ctx), dx.to_host(ctx), dgamma.to_host(ctx), dbeta.to_host(ctx)};
      for (int k = 0; k < 4; ++k) {
        if (run == 0)
          first[k] = got[k];
        else
          EXPECT_EQ(got[k], first[k]) << "output " << k << " of " << shape_string(shape) << " differs";
      }
    }
  }
}

TEST(BatchNorm, RejectsBadArgumentsBeforeEnqueueing) {
  Context& ctx = testing::device();
  Tensor x = Tensor::zeros(ctx, {6, 4, 1, 1}), out = Tensor::zeros(ctx, {6, 4, 1, 1}), c4 = Tensor::zeros(ctx, {4});
  Tensor c3 = Tensor::zeros(ctx, {3}), wrong_out = Tensor::zeros(ctx, {4, 6, 1, 1});
  BatchNormState state = BatchNormState::create(ctx, 4);
  BatchNormSaved saved;
  const auto train = BatchNormMode::Train;
  EXPECT_THROW(batchnorm2d_forward(ctx, x, nullptr, nullptr, state, train, wrong_out, saved), Error);
  EXPECT_THROW(batchnorm2d_forward(ctx, x, &c4, nullptr, state, train, out, saved), Error);  // gamma without beta
  EXPECT_THROW(batchnorm2d_forward(ctx, x, &c3, &c3, state, train, out, saved), Error);      // wrong channel count
  EXPECT_THROW(batchnorm2d_forward(ctx, x, nullptr, nullptr, state, train, out, saved, {&wrong_out, true}),
               Error);  // residual shape
  Tensor rows = Tensor::zeros(ctx, {6, 4});
  EXPECT_THROW(batchnorm2d_forward(ctx, rows, nullptr, nullptr, state, train, rows, saved), Error);  // not NCHW
  Tensor one = Tensor::zeros(ctx, {1, 4, 1, 1}), empty = Tensor::zeros(ctx, {0, 4, 1, 1});
  EXPECT_THROW(batchnorm2d_forward(ctx, one, nullptr, nullptr, state, train, one, saved), Error);  // var of 1 value
  EXPECT_THROW(batchnorm2d_forward(ctx, empty, nullptr, nullptr, state, BatchNormMode::Eval, empty, saved), Error);
  BatchNormState state3 = BatchNormState::create(ctx, 3);
  EXPECT_THROW(batchnorm2d_forward(ctx, x, nullptr, nullptr, state3, train, out, saved), Error);
  BatchNormState bad = BatchNormState::create(ctx, 4);
  bad.momentum = 1.5f;
  EXPECT_THROW(batchnorm2d_forward(ctx, x, nullptr, nullptr, bad, train, out, saved), Error);
  bad.momentum = 0.1f;
  bad.eps = 0.0f;
  EXPECT_THROW(batchnorm2d_forward(ctx, x, nullptr, nullptr, bad, train, out, saved), Error);
  EXPECT_EQ(state.num_batches_tracked, 0);
  EXPECT_THROW(BatchNormState::create(ctx, 0), Error);

  batchnorm2d_forward(ctx, x, &c4, &c4, state, train, out, saved);
  Tensor dx = Tensor::zeros(ctx, {6, 4, 1, 1}), dg = Tensor::zeros(ctx, {4}), db = Tensor::zeros(ctx, {4});
  EXPECT_THROW(batchnorm2d_backward(ctx, wrong_out, x, &c4, saved, dx, &dg, &db), Error);    // dout shape
  EXPECT_THROW(batchnorm2d_backward(ctx, out, x, &c4, saved, dx, nullptr, nullptr), Error);  // no dgamma
  EXPECT_THROW(batchnorm2d_backward(ctx, out, x, nullptr, saved, dx, &dg, &db), Error);      // dgamma without gamma
  EXPECT_THROW(batchnorm2d_backward(ctx, out, x, &c4, saved, dx, &c3, &db), Error);          // dgamma wrong size
  Tensor x8 = Tensor::zeros(ctx, {8, 4, 1, 1});
  EXPECT_THROW(batchnorm2d_backward(ctx, x8, x8, &c4, saved, x8, &dg, &db), Error);  // saved from another batch
}

}  // namespace rayonet

namespace rayonet {

// Steady-state throughput of BatchNorm1d on the decoder's 65536 x 256 ray batch (buffers
// reused, as in training); run with --gtest_also_run_disabled_tests.
TEST(BatchNorm, DISABLED_Throughput) {
  Context& ctx = testing::device();
  const Shape shape{65536, 256};
  const std::size_t n = static_cast<std::size_t>(shape_numel(shape));
  Tensor x = Tensor::from_host(ctx, shape, testing::fast_random_vector(n, 50)), out = Tensor::empty(ctx, shape);
  Tensor dout = Tensor::from_host(ctx, shape, testing::fast_random_vector(n, 51)), dx = Tensor::empty(ctx, shape);
  Tensor gamma = Tensor::from_host(ctx, {256}, testing::random_vector(256, 52)), beta = Tensor::zeros(ctx, {256});
  Tensor dgamma = Tensor::empty(ctx, {256}), dbeta = Tensor::empty(ctx, {256});
  BatchNormState state = BatchNormState::create(ctx, 256);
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
  time("batchnorm1d_forward train", 3 * mb,  // read x twice (statistics, normalise), write out
       [&] { batchnorm1d_forward(ctx, x, &gamma, &beta, state, BatchNormMode::Train, out, saved); });
  time("batchnorm1d_forward eval", 2 * mb,
       [&] { batchnorm1d_forward(ctx, x, &gamma, &beta, state, BatchNormMode::Eval, out, saved); });
  batchnorm1d_forward(ctx, x, &gamma, &beta, state, BatchNormMode::Train, out, saved);
  time("batchnorm1d_backward train", 5 * mb,  // read dout and x twice, write dx
       [&] { batchnorm1d_backward(ctx, dout, x, &gamma, saved, dx, &dgamma, &dbeta); });
}

}  // namespace rayonet

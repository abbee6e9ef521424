// The whole network against the PyTorch reference (tests/reference/rayonet_reference.py) on the
// tiny-config fixture: logits in eval and train mode, the loss, every parameter gradient and the
// running statistics after one step. The reference ran in float64; we run in float32.
#include <algorithm>
#include <cmath>
#include <iostream>

#include "core/io/safetensors.hpp"
#include "core/model/rayonet.hpp"
#include "core/ops/loss.hpp"
#include "runtime/hash.hpp"
#include "tests/model/parity_fixture.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

using testing::max_abs;

const std::vector<float>& values(const std::string& name) { return testing::fixture_tensor(name).values; }

struct Loaded {
  RayONet net;
  RayBatch batch;
  explicit Loaded(Context& ctx)
      : net(ctx, ModelConfig::tiny()),
        batch(RayBatch::from_host(ctx, ModelConfig::tiny().image_size, values("in.image"), values("in.p"),
                                  values("in.s"))) {
    testing::load_fixture_state(ctx, net.weights());
  }
};

double norm(const std::vector<float>& v) {
  double s = 0;
  for (float x : v) s += static_cast<double>(x) * x;
  return std::sqrt(s);
}

// ||a - b|| / ||b||, the relative error the parity criteria use.
double relative_error(const std::vector<float>& a, const std::vector<float>& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d += (static_cast<double>(a[i]) - b[i]) * (static_cast<double>(a[i]) - b[i]);
  return std::sqrt(d) / norm(b);
}

double max_error(const std::vector<float>& a, const std::vector<float>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(static_cast<double>(a[i]) - b[i]));
  return m;
}

}  // namespace

// Logits: a few hundred fp32 operations deep; measured errors are ~1e-6 against values up to ~6.
TEST(RayONetParity, EvalLogitsMatchTheReference) {
  Context& ctx = testing::device();
  Loaded m(ctx);
  const auto logits = m.net.forward(m.batch, BatchNormMode::Eval).to_host(ctx);
  const auto& want = values("out.eval.logits");
  std::cout << "eval logits: max abs error " << max_error(logits, want) << " (max |logit| " << max_abs(want) << ")\n";
  ::testing::Test::RecordProperty("eval_logits_max_error", std::to_string(max_error(logits, want)));
  EXPECT_LT(relative_error(logits, want), 1e-4);
  std::cout << "eval logits: relative error " << relative_error(logits, want) << "\n";
  EXPECT_TRUE(testing::all_close(logits, want, 2e-5, 1e-5));
  EXPECT_TRUE(testing::all_close(m.net.global_feature().to_host(ctx), values("out.eval.z"), 1e-5, 1e-5));
}

TEST(RayONetParity, TrainStepMatchesLossGradientsAndRunningStatistics) {
  Context& ctx = testing::device();
  Loaded m(ctx);
  Tensor logits = m.net.forward(m.batch, BatchNormMode::Train);
  const auto& want_logits = values("out.train.logits");
  const double logit_err = max_error(logits.to_host(ctx), want_logits);
  std::cout << "train logits: max abs error " << logit_err << " (max |logit| " << max_abs(want_logits) << ")\n";
  EXPECT_LT(relative_error(logits.to_host(ctx), want_logits), 1e-4);
  std::cout << "train logits: relative error " << relative_error(logits.to_host(ctx), want_logits) << "\n";
  EXPECT_TRUE(testing::all_close(logits.to_host(ctx), want_logits, 2e-5, 1e-5));

  Tensor targets = Tensor::from_host(ctx, logits.shape(), values("in.occupancy"));
  Tensor loss = Tensor::empty(ctx, {1});
  bce_with_logits_forward(ctx, logits, targets, loss);
  const float got_loss = loss.to_host(ctx)[0], want_loss = values("out.train.loss")[0];
  std::cout << "loss: " << got_loss << " vs reference " << want_loss << "\n";
  EXPECT_NEAR(got_loss, want_loss, 1e-5 * std::fabs(want_loss));

  Tensor dlogits = Tensor::empty(ctx, logits.shape());
  bce_with_logits_backward(ctx, logits, targets, 1.0f, dlogits);
  ctx.fill(m.net.weights().flat_grads().buffer(), std::nanf(""));  // any gradient not written fails
  m.net.backward(dlogits);

  // Parameter gradients: relative error ||got - want|| / ||want|| under 1e-3 per tensor (the
  // parity criterion). Five tensors are exactly zero in exact arithmetic (biases feeding a
  // train-mode BatchNorm: the reference holds ~1e-17, fp32 ~1e-7), where a relative error is
  // meaningless; those are held to 1e-6 of the largest gradient norm instead.
  double largest_norm = 0;
  for (const auto& spec : m.net.weights().specs())
    if (spec.trainable()) largest_norm = std::max(largest_norm, norm(values("grad." + spec.name)));
  double worst = 0;
  std::string worst_name;
  for (const auto& spec : m.net.weights().specs()) {
    if (!spec.trainable()) continue;
    const auto got = m.net.weights().grad(spec.name).to_host(ctx);
    const auto& want = values("grad." + spec.name);
    const double want_norm = norm(want);
    if (want_norm < 1e-6 * largest_norm) {
      double diff = 0;
      for (std::size_t i = 0; i < got.size(); ++i) diff += (got[i] - want[i]) * (got[i] - static_cast<double>(want[i]));
      EXPECT_LT(std::sqrt(diff), 1e-6 * largest_norm) << spec.name << " should be (almost) zero";
      continue;
    }
    const double rel = relative_error(got, want);
    EXPECT_LT(rel, 1e-3) << spec.name << " (norm " << want_norm << ")";
    if (rel > worst) {
      worst = rel;
      worst_name = spec.name + " (norm " + std::to_string(want_norm) + ")";
    }
  }
  std::cout << "parameter gradients: worst relative error " << worst << " in " << worst_name << "\n";
  ::testing::Test::RecordProperty("grad_worst_relative_error", std::to_string(worst));

  for (const auto& spec : m.net.weights().specs()) {
    if (spec.kind == ParamKind::RunningMean || spec.kind == ParamKind::RunningVar) {
      EXPECT_TRUE(testing::all_close(m.net.weights().tensor(spec.name).to_host(ctx), values("running." + spec.name),
                                     1e-5, 1e-5))
          << spec.name;
    }
  }
  EXPECT_EQ(m.net.weights().num_batches_tracked("encoder.features.bn1"), 4);
  EXPECT_EQ(m.net.weights().num_batches_tracked("decoder.bn.bn"), 4);
}

// The weights of tests/reference/make_fixtures.py's formula_weights(), computed the same way.
void set_formula_weights(Context& ctx, ModelWeights& w) {
  for (const auto& spec : w.specs()) {
    if (spec.kind == ParamKind::NumBatchesTracked) continue;
    const double phase = static_cast<double>(fnv1a64(spec.name) % 1000) / 100.0;
    const double amplitude = spec.shape.size() > 1 ? 1.0 / std::sqrt(static_cast<double>(spec.numel() / spec.shape[0])) : 0.5;
    std::vector<float> v(static_cast<std::size_t>(spec.numel()));
    for (std::size_t i = 0; i < v.size(); ++i) {
      const double wave = std::sin(0.7 * static_cast<double>(i) + phase);
      v[i] = static_cast<float>(spec.kind == ParamKind::RunningVar ? 1.0 + 0.5 * wave * wave : amplitude * wave);
    }
    ctx.write(w.tensor(spec.name).buffer(), v.data());
  }
}

// The full-width network (default config, 224x224) in eval mode against the reference.
TEST(RayONetParity, FullSizeEvalForwardMatchesTheReference) {
  Context& ctx = testing::device();
  const TensorFile f = load_safetensors(std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/full_model_forward.safetensors");
  RayONet net(ctx, ModelConfig{});
  set_formula_weights(ctx, net.weights());
  const RayBatch batch = RayBatch::from_host(ctx, 224, f.find("in.image")->values, f.find("in.p")->values,
                                             f.find("in.s")->values);
  const auto logits = net.forward(batch, BatchNormMode::Eval).to_host(ctx);
  const auto& want = f.find("out.eval.logits")->values;
  const double z_err = relative_error(net.global_feature().to_host(ctx), f.find("out.eval.z")->values);
  const double c_err = relative_error(net.sampled_local().to_host(ctx), f.find("out.eval.local_sampled")->values);
  const double err = relative_error(logits, want);
  std::cout << "full size eval: relative error z " << z_err << ", C_p " << c_err << ", logits " << err
            << " (max |logit| " << max_abs(want) << ")\n";
  ::testing::Test::RecordProperty("full_eval_logits_relative_error", std::to_string(err));
  EXPECT_LT(z_err, 1e-4);
  EXPECT_LT(c_err, 1e-4);
  EXPECT_LT(err, 1e-4);
}

TEST(RayONet, BackwardWithoutTrainForwardIsAnError) {
  Context& ctx = testing::device();
  Loaded m(ctx);
  Tensor logits = m.net.forward(m.batch, BatchNormMode::Eval);
  EXPECT_THROW(m.net.backward(logits), Error);
  EXPECT_THROW(RayBatch::from_host(ctx, 64, values("in.image"), {0.5f, 0.5f, 0.5f}, values("in.s")), Error);
  EXPECT_THROW(RayBatch::from_host(ctx, 32, values("in.image"), values("in.p"), values("in.s")), Error);
}

}  // namespace rayonet

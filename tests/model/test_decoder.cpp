// The mixer J and decoder D (core/model/decoder.hpp) against the PyTorch reference: the
// fixture of tests/reference/make_fixtures.py holds ModelConfig::tiny() weights, the decoder's
// inputs (p, s, and the encoder's z and C_p) and its outputs and gradients in eval and train
// mode, computed in float64 and stored as float32. We compute in float32, so each comparison
// has a tolerance a few times the worst error measured here (PoCL 3.1, CPU); the test prints
// the measured errors.
#include <algorithm>
#include <cmath>
#include <iostream>

#include "core/model/decoder.hpp"
#include "core/ops/pointwise.hpp"
#include "tests/model/parity_fixture.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

using testing::max_abs;
using testing::fixture_tensor;
using testing::max_abs_diff;

void load_initial_state(Context& ctx, ModelWeights& w) { testing::load_fixture_state(ctx, w); }

// The fixture keeps ray tensors as [B, T, D]; we take them as [B * T, D].
Tensor upload(Context& ctx, const std::string& name, const Shape& shape) {
  return Tensor::from_host(ctx, shape, fixture_tensor(name).values);
}

struct Sizes {
  std::int64_t B, T, R;
};
Sizes fixture_sizes() {
  const HostTensor& p = fixture_tensor("in.p");
  return {p.shape[0], p.shape[1], p.shape[0] * p.shape[1]};
}

// mode is "eval" or "train": which pass of the reference produced z and C_p.
DecoderInputs fixture_inputs(Context& ctx, const std::string& mode) {
  const ModelConfig cfg = ModelConfig::tiny();
  const Sizes n = fixture_sizes();
  return {upload(ctx, "in.p", {n.R, 2}), upload(ctx, "out." + mode + ".local_sampled", {n.R, cfg.local_dim}),
          upload(ctx, "out." + mode + ".z", {n.B, cfg.global_dim}), upload(ctx, "in.s", {n.B})};
}

// Prints the measured error of a group (and records it in the gtest XML output).
void report(const std::string& group, double err, double scale) {
  std::cout << "[decoder parity] " << group << ": max abs error " << err << " (max |reference| " << scale << ")\n";
  ::testing::Test::RecordProperty(group + "_max_abs_error", std::to_string(err));
}

// A train-mode forward and backward from the fixture's initial state, with its dLoss/dlogits.
struct TrainStep {
  std::vector<float> logits, dlocal, dz;
};
TrainStep train_step(Context& ctx, ModelWeights& w) {
  const ModelConfig cfg = ModelConfig::tiny();
  const Sizes n = fixture_sizes();
  const DecoderInputs in = fixture_inputs(ctx, "train");
  Tensor logits = Tensor::empty(ctx, {n.R, cfg.samples});
  DecoderCache cache;
  decoder_forward(ctx, w, in, BatchNormMode::Train, logits, cache);
  const Tensor dlogits = upload(ctx, "grad.out.logits", {n.R, cfg.samples});
  Tensor dlocal = Tensor::empty(ctx, {n.R, cfg.local_dim}), dz = Tensor::empty(ctx, {n.B, cfg.global_dim});
  decoder_backward(ctx, w, in, cache, dlogits, dlocal, dz);
  return {logits.to_host(ctx), dlocal.to_host(ctx), dz.to_host(ctx)};
}

bool is_decoder(const ParamSpec& s) { return s.name.rfind("decoder.", 0) == 0; }

}  // namespace

// Eval mode from the initial state: the running statistics normalise, nothing changes.
// Measured: max abs error 1.7e-6 on logits of up to 4.0.
TEST(DecoderParity, EvalForwardMatchesReference) {
  Context& ctx = testing::device();
  const ModelConfig cfg = ModelConfig::tiny();
  const Sizes n = fixture_sizes();
  ModelWeights w(ctx, cfg);
  load_initial_state(ctx, w);
  const auto stats_before = w.to_tensor_file(ctx);
  Tensor logits = Tensor::empty(ctx, {n.R, cfg.samples});
  DecoderCache cache;
  decoder_forward(ctx, w, fixture_inputs(ctx, "eval"), BatchNormMode::Eval, logits, cache);

  const auto& want = fixture_tensor("out.eval.logits").values;
  const auto got = logits.to_host(ctx);
  report("logits_eval", max_abs_diff(got, want), max_abs(want));
  EXPECT_TRUE(testing::all_close(got, want, 5e-6, 1e-6));
  EXPECT_EQ(w.num_batches_tracked("decoder.block0.bn_0.bn"), 3);
  EXPECT_EQ(w.tensor("decoder.bn.bn.running_mean").to_host(ctx), stats_before.find("decoder.bn.bn.running_mean")->values);
}

// Train mode: batch statistics over all 32 rays of both images, and one momentum-0.1 update of
// every decoder running statistic. Measured: logits 2.5e-6 (of up to 6.5), running
// statistics 2.4e-7 (of up to 1.6).
TEST(DecoderParity, TrainForwardMatchesReferenceAndUpdatesRunningStatistics) {
  Context& ctx = testing::device();
  const ModelConfig cfg = ModelConfig::tiny();
  const Sizes n = fixture_sizes();
  ModelWeights w(ctx, cfg);
  load_initial_state(ctx, w);
  Tensor logits = Tensor::empty(ctx, {n.R, cfg.samples});
  DecoderCache cache;
  decoder_forward(ctx, w, fixture_inputs(ctx, "train"), BatchNormMode::Train, logits, cache);

  const auto& want = fixture_tensor("out.train.logits").values;
  const auto got = logits.to_host(ctx);
  report("logits_train", max_abs_diff(got, want), max_abs(want));
  EXPECT_TRUE(testing::all_close(got, want, 5e-6, 1e-6));

  double stats_err = 0, stats_scale = 0;
  int layers = 0;
  for (const auto& s : w.specs()) {
    if (!is_decoder(s) || s.trainable()) continue;
    const HostTensor& ref = fixture_tensor("running." + s.name);
    if (s.kind == ParamKind::NumBatchesTracked) {
      const std::string bn = s.name.substr(0, s.name.rfind('.'));
      EXPECT_EQ(w.num_batches_tracked(bn), ref.ints.at(0)) << bn;
      EXPECT_EQ(w.num_batches_tracked(bn), 4) << bn;  // 3 in the initial state, plus this batch
      ++layers;
      continue;
    }
    const auto ours = w.tensor(s.name).to_host(ctx);
    stats_err = std::max(stats_err, max_abs_diff(ours, ref.values));
    stats_scale = std::max(stats_scale, max_abs(ref.values));
    EXPECT_TRUE(testing::all_close(ours, ref.values, 1e-6, 1e-6)) << s.name;
  }
  EXPECT_EQ(layers, 2 * cfg.decoder_blocks + 1);
  report("running_stats", stats_err, stats_scale);
}

// Backward from the reference's dLoss/dlogits: every decoder parameter gradient, dC_p and dz.
// The gradient buffer starts as NaN, so a gradient that is not written fails. One absolute
// tolerance for all parameter gradients, since five of them are exactly zero in exact
// arithmetic (biases feeding a train-mode BatchNorm, whose mean subtraction cancels them:
// fc_geo2.fc_1, block*.fc_0, block*.fc_1); the reference has ~1e-17 there, float32 ~1e-7.
// Measured (largest gradient 1.43): parameter gradients 7.5e-7 (fc_geo1.fc_1.bias), dlocal
// 3.6e-7 (of 0.81), dz 2.4e-7 (of 1.35).
TEST(DecoderParity, BackwardMatchesReferenceGradients) {
  Context& ctx = testing::device();
  const ModelConfig cfg = ModelConfig::tiny();
  ModelWeights w(ctx, cfg);
  load_initial_state(ctx, w);
  Tensor grads = w.flat_grads();
  fill(ctx, grads, std::nanf(""));
  const TrainStep step = train_step(ctx, w);

  double param_err = 0, param_scale = 0;
  int compared = 0;
  for (const auto& s : w.specs()) {
    if (!is_decoder(s) || !s.trainable()) continue;
    const auto& want = fixture_tensor("grad." + s.name).values;
    const auto got = w.grad(s.name).to_host(ctx);
    param_err = std::max(param_err, max_abs_diff(got, want));
    param_scale = std::max(param_scale, max_abs(want));
    EXPECT_TRUE(testing::all_close(got, want, 5e-6, 1e-4)) << s.name;
    ++compared;
  }
  EXPECT_EQ(compared, 4 * cfg.mixer_blocks + 1 + 12 * cfg.decoder_blocks + 6);  // one shortcut
  report("param_grads", param_err, param_scale);

  const auto& want_local = fixture_tensor("grad.out.local_sampled").values;
  report("dlocal", max_abs_diff(step.dlocal, want_local), max_abs(want_local));
  EXPECT_TRUE(testing::all_close(step.dlocal, want_local, 3e-6, 1e-4));
  const auto& want_z = fixture_tensor("grad.out.z").values;
  report("dz", max_abs_diff(step.dz, want_z), max_abs(want_z));
  EXPECT_TRUE(testing::all_close(step.dz, want_z, 3e-6, 1e-4));
}

// Fixed summation orders everywhere: a second train step from the same state gives the same bits.
TEST(Decoder, TrainStepIsBitwiseDeterministic) {
  Context& ctx = testing::device();
  ModelWeights first(ctx, ModelConfig::tiny()), second(ctx, ModelConfig::tiny());
  load_initial_state(ctx, first);
  load_initial_state(ctx, second);
  const TrainStep a = train_step(ctx, first), b = train_step(ctx, second);
  EXPECT_EQ(a.logits, b.logits);
  EXPECT_EQ(a.dlocal, b.dlocal);
  EXPECT_EQ(a.dz, b.dz);
  EXPECT_EQ(first.flat_grads().to_host(ctx), second.flat_grads().to_host(ctx));
  EXPECT_EQ(first.to_tensor_file(ctx).find("decoder.block1.bn_1.bn.running_var")->values,
            second.to_tensor_file(ctx).find("decoder.block1.bn_1.bn.running_var")->values);
}

TEST(Decoder, RejectsMismatchedShapesBeforeEnqueueing) {
  Context& ctx = testing::device();
  const ModelConfig cfg = ModelConfig::tiny();
  const Sizes n = fixture_sizes();
  ModelWeights w(ctx, cfg);
  load_initial_state(ctx, w);
  const DecoderInputs good = fixture_inputs(ctx, "train");
  Tensor logits = Tensor::empty(ctx, {n.R, cfg.samples});
  DecoderCache cache;
  const auto expect_rejected = [&](const DecoderInputs& in, Tensor& out, const std::string& fragment) {
    try {
      decoder_forward(ctx, w, in, BatchNormMode::Train, out, cache);
      ADD_FAILURE() << "accepted; expected an error mentioning " << fragment;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  DecoderInputs wide_local = good;
  wide_local.local = Tensor::zeros(ctx, {n.R, cfg.local_dim + 1});
  expect_rejected(wide_local, logits, "local is");
  DecoderInputs three_images = good;
  three_images.z = Tensor::zeros(ctx, {3, cfg.global_dim});
  three_images.scale = Tensor::zeros(ctx, {3});
  expect_rejected(three_images, logits, "rays do not split into 3 images");
  DecoderInputs short_scale = good;
  short_scale.scale = Tensor::zeros(ctx, {1});
  expect_rejected(short_scale, logits, "scale is");
  Tensor narrow_logits = Tensor::empty(ctx, {n.R, cfg.samples - 1});
  expect_rejected(good, narrow_logits, "logits is");
  EXPECT_EQ(w.num_batches_tracked("decoder.bn.bn"), 3);  // no statistics were taken

  decoder_forward(ctx, w, good, BatchNormMode::Train, logits, cache);
  Tensor dlocal = Tensor::empty(ctx, {n.R, cfg.local_dim}), dz = Tensor::empty(ctx, {n.B, cfg.global_dim});
  Tensor dlogits_t = Tensor::zeros(ctx, {cfg.samples, n.R}), dz_t = Tensor::empty(ctx, {cfg.global_dim, n.B});
  EXPECT_THROW(decoder_backward(ctx, w, good, cache, dlogits_t, dlocal, dz), Error);
  EXPECT_THROW(decoder_backward(ctx, w, good, cache, logits, dlocal, dz_t), Error);
  DecoderInputs half = good;  // other inputs than the cache's forward pass
  half.points = good.points.slice_rows(0, n.R / 2);
  half.local = good.local.slice_rows(0, n.R / 2);
  Tensor half_logits = Tensor::empty(ctx, {n.R / 2, cfg.samples}), half_local = dlocal.slice_rows(0, n.R / 2);
  EXPECT_THROW(decoder_backward(ctx, w, half, cache, half_logits, half_local, dz), Error);
}

// The shipping configuration (258 -> 256 mixer, 5 blocks, 128 logits) at 1024 rays of 4
// images, eval mode, SPEC initialisation: runs and gives finite, ray-dependent logits.
TEST(Decoder, FullConfigEvalForwardIsFinite) {
  Context& ctx = testing::device();
  const ModelConfig cfg;
  const std::int64_t B = 4, T = 256, R = B * T;
  ModelWeights w(ctx, cfg);
  w.initialize(ctx, 11);
  const auto n = [](std::int64_t v) { return static_cast<std::size_t>(v); };
  const DecoderInputs in{Tensor::from_host(ctx, {R, 2}, testing::random_vector(n(R * 2), 1, 0.0f, 1.0f)),
                         Tensor::from_host(ctx, {R, cfg.local_dim},
                                           testing::random_vector(n(R * cfg.local_dim), 2, -0.12f, 0.12f)),
                         Tensor::from_host(ctx, {B, cfg.global_dim}, testing::random_vector(n(B * cfg.global_dim), 3)),
                         Tensor::from_host(ctx, {B}, std::vector<float>(n(B), cfg.default_scale))};
  Tensor logits = Tensor::empty(ctx, {R, cfg.samples});
  DecoderCache cache;
  decoder_forward(ctx, w, in, BatchNormMode::Eval, logits, cache);
  const auto got = logits.to_host(ctx);
  ASSERT_EQ(got.size(), n(R * cfg.samples));
  for (float v : got) ASSERT_TRUE(std::isfinite(v));
  EXPECT_GT(*std::max_element(got.begin(), got.end()), *std::min_element(got.begin(), got.end()));
}

}  // namespace rayonet

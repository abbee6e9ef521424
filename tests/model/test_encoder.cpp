// The encoder H (core/model/encoder.hpp) against the PyTorch reference: the fixture of
// tests/reference/make_fixtures.py holds ModelConfig::tiny() weights, a [2, 3, 64, 64] image,
// z and the local map C in eval and train mode, the running statistics after the train pass,
// and, from dLoss/dz and dLoss/dC, the gradient of every encoder parameter, computed in float64
// and stored as float32. We compute in float32, so each comparison has a tolerance a few times
// the worst error measured here (PoCL 3.1, CPU); the test prints the measured errors.
#include <algorithm>
#include <cmath>
#include <iostream>

#include "core/model/encoder.hpp"
#include "tests/model/parity_fixture.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

using testing::max_abs;
using testing::fixture_tensor;
using testing::max_abs_diff;

void load_initial_state(Context& ctx, ModelWeights& w) { testing::load_fixture_state(ctx, w); }

Tensor upload(Context& ctx, const std::string& name) {
  const HostTensor& t = fixture_tensor(name);
  return Tensor::from_host(ctx, t.shape, t.values);
}

// Prints the measured error of a group (and records it in the gtest XML output).
void report(const std::string& group, double err, double scale) {
  std::cout << "[encoder parity] " << group << ": max abs error " << err << " (max |reference| " << scale << ")\n";
  ::testing::Test::RecordProperty(group + "_max_abs_error", std::to_string(err));
}

bool is_encoder(const ParamSpec& s) { return s.name.rfind("encoder.", 0) == 0; }

// The encoder's outputs for the fixture image.
struct Outputs {
  Tensor z, local;
};
Outputs empty_outputs(Context& ctx) {
  const ModelConfig cfg = ModelConfig::tiny();
  const std::int64_t B = fixture_tensor("in.image").shape[0], half = cfg.image_size / 2;
  return {Tensor::empty(ctx, {B, cfg.global_dim}), Tensor::empty(ctx, {B, half, half, cfg.local_dim})};
}

// Rays at every pixel of the S/2 local map, (u, v) = (x, y) / (S/2 - 1) (align_corners), in
// rows b * T + y * S/2 + x: sampling C there is C itself, so the ray path the network trains
// with takes the reference's full-map dLoss/dC as it is. For the fixture, 2 images x 1024
// rays: the training size.
std::vector<float> pixel_rays(std::int64_t images, std::int64_t side) {
  std::vector<float> coords;
  for (std::int64_t b = 0; b < images; ++b)
    for (std::int64_t y = 0; y < side; ++y)
      for (std::int64_t x = 0; x < side; ++x) {
        coords.push_back(static_cast<float>(x) / static_cast<float>(side - 1));
        coords.push_back(static_cast<float>(y) / static_cast<float>(side - 1));
      }
  return coords;
}

// An NCHW map [B, C, H, W] as the rows of pixel_rays, [B * H * W, C]: its channels-last layout.
std::vector<float> map_as_rays(const HostTensor& map) {
  const std::int64_t B = map.shape[0], C = map.shape[1], HW = map.shape[2] * map.shape[3];
  std::vector<float> rows(map.values.size());
  for (std::int64_t b = 0; b < B; ++b)
    for (std::int64_t c = 0; c < C; ++c)
      for (std::int64_t q = 0; q < HW; ++q)
        rows[static_cast<std::size_t>((b * HW + q) * C + c)] =
            map.values[static_cast<std::size_t>((b * C + c) * HW + q)];
  return rows;
}

// A train-mode forward and backward from the fixture's initial state on the path training
// runs (C at the rays, encoder_local_at_rays / encoder_backward_at_rays), at every pixel, fed
// the reference's dLoss/dz and dLoss/dC.
struct TrainStep {
  std::vector<float> z, local, grads;
};
TrainStep train_step(Context& ctx, ModelWeights& w) {
  const ModelConfig& cfg = w.config();
  Outputs out = empty_outputs(ctx);
  Tensor no_map;
  EncoderCache cache;
  encoder_forward(ctx, w, upload(ctx, "in.image"), BatchNormMode::Train, out.z, no_map, cache);
  const std::int64_t B = out.z.dim(0), half = cfg.image_size / 2;
  Tensor local = Tensor::empty(ctx, {B * half * half, cfg.local_dim});
  encoder_local_at_rays(ctx, w, pixel_rays(B, half), cache, local);
  const Tensor dlocal = Tensor::from_host(ctx, local.shape(), map_as_rays(fixture_tensor("grad.out.local")));
  encoder_backward_at_rays(ctx, w, cache, upload(ctx, "grad.out.z"), dlocal);
  return {out.z.to_host(ctx), local.to_host(ctx), w.flat_grads().to_host(ctx)};
}

}  // namespace

// Eval mode from the initial state: the running statistics normalise, nothing changes.
// Measured: z 8.9e-8 (of up to 0.70), local 7.2e-7 (of up to 1.4).
TEST(EncoderParity, EvalForwardMatchesReference) {
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig::tiny());
  load_initial_state(ctx, w);
  const TensorFile before = w.to_tensor_file(ctx);
  Outputs out = empty_outputs(ctx);
  EncoderCache cache;
  encoder_forward(ctx, w, upload(ctx, "in.image"), BatchNormMode::Eval, out.z, out.local, cache);

  for (const char* name : {"z", "local"}) {
    // The reference's map is NCHW, rayonet's channels last.
    const HostTensor& ref = fixture_tensor(std::string("out.eval.") + name);
    const std::vector<float> want = std::string(name) == "z" ? ref.values : map_as_rays(ref);
    const auto got = (std::string(name) == "z" ? out.z : out.local).to_host(ctx);
    report(std::string(name) + "_eval", max_abs_diff(got, want), max_abs(want));
    EXPECT_TRUE(testing::all_close(got, want, 3e-6, 1e-6)) << name;
  }
  EXPECT_EQ(w.num_batches_tracked("encoder.features.layer2.0.downsample.1"), 3);
  EXPECT_EQ(w.tensor("encoder.features.bn1.running_var").to_host(ctx),
            before.find("encoder.features.bn1.running_var")->values);
}

// Train mode: batch statistics, and one momentum-0.1 update of every encoder running
// statistic (the counters go from 3 to 4). Measured: z 1.6e-6 (of up to 0.78), local 4.6e-6
// (of up to 2.5), running statistics 1.8e-7 (of up to 1.4).
TEST(EncoderParity, TrainForwardMatchesReferenceAndUpdatesRunningStatistics) {
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig::tiny());
  load_initial_state(ctx, w);
  Outputs out = empty_outputs(ctx);
  EncoderCache cache;
  encoder_forward(ctx, w, upload(ctx, "in.image"), BatchNormMode::Train, out.z, out.local, cache);

  for (const char* name : {"z", "local"}) {
    // The reference's map is NCHW, rayonet's channels last.
    const HostTensor& ref = fixture_tensor(std::string("out.train.") + name);
    const std::vector<float> want = std::string(name) == "z" ? ref.values : map_as_rays(ref);
    const auto got = (std::string(name) == "z" ? out.z : out.local).to_host(ctx);
    report(std::string(name) + "_train", max_abs_diff(got, want), max_abs(want));
    EXPECT_TRUE(testing::all_close(got, want, 1e-5, 1e-5)) << name;
  }

  double stats_err = 0, stats_scale = 0;
  int layers = 0;
  for (const auto& s : w.specs()) {
    if (!is_encoder(s) || s.trainable()) continue;
    const HostTensor& ref = fixture_tensor("running." + s.name);
    if (s.kind == ParamKind::NumBatchesTracked) {
      const std::string bn = s.name.substr(0, s.name.rfind('.'));
      EXPECT_EQ(w.num_batches_tracked(bn), ref.ints.at(0)) << bn;
      EXPECT_EQ(ref.ints.at(0), 4) << bn;
      ++layers;
      continue;
    }
    const auto got = w.tensor(s.name).to_host(ctx);
    stats_err = std::max(stats_err, max_abs_diff(got, ref.values));
    stats_scale = std::max(stats_scale, max_abs(ref.values));
    EXPECT_TRUE(testing::all_close(got, ref.values, 1e-6, 1e-6)) << s.name;
  }
  EXPECT_EQ(layers, 20);  // stem bn1, 8 blocks x 2, 3 downsample BNs
  report("running_stats", stats_err, stats_scale);
}

// Every encoder parameter gradient from the reference's dLoss/dz and dLoss/dC (train mode),
// through the ray path at every pixel; C there is the reference's full map.
// Each tensor is compared with one atol = kGradTol * its largest |reference| value, not a
// per-element rtol: an element is a sum of many products of both signs, so a small element
// carries the rounding error of the large terms, and the tiny network's train-mode BNs (as
// few as 2 images x 2 x 2 pixels per channel in layer4) subtract their batch means in
// backward, which cancels most of dy and leaves that rounding in place. Measured (max abs
// error / max |reference| per tensor): at most 8.8e-6 (layer4.0.bn2.weight 3.8e-6 of 0.43);
// conv1.weight 1.0e-4 of 31, fc.weight 1.3e-5 of 2.5, conv_local.weight 1.8e-6 of 0.86.
// Perturbing one weight of layer2.1.conv1 by 1e-3 fails every group by far.
TEST(EncoderParity, BackwardMatchesReferenceGradients) {
  constexpr double kGradTol = 5e-5;
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig::tiny());
  load_initial_state(ctx, w);
  const TrainStep step = train_step(ctx, w);
  const HostTensor& want_local = fixture_tensor("out.train.local");
  report("local_train_at_rays", max_abs_diff(step.local, map_as_rays(want_local)), max_abs(want_local.values));
  EXPECT_TRUE(testing::all_close(step.local, map_as_rays(want_local), 1e-5, 1e-5));

  int compared = 0;
  for (const auto& s : w.specs()) {
    if (!is_encoder(s) || !s.trainable()) continue;
    const auto& want = fixture_tensor("grad." + s.name).values;
    const auto got = w.grad(s.name).to_host(ctx);
    const double scale = max_abs(want), err = max_abs_diff(got, want);
    report("grad." + s.name, err, scale);
    EXPECT_TRUE(testing::all_close(got, want, kGradTol * scale, 0.0)) << s.name;
    ++compared;
  }
  EXPECT_EQ(compared, 66);  // stem 3, 8 blocks x 6, 3 downsamples x 3, fc, fc_global, conv_local 2 each
}

// Two train steps from the same state give bitwise-identical outputs and gradients.
TEST(EncoderParity, TrainStepIsDeterministic) {
  Context& ctx = testing::device();
  ModelWeights a(ctx, ModelConfig::tiny()), b(ctx, ModelConfig::tiny());
  load_initial_state(ctx, a);
  load_initial_state(ctx, b);
  const TrainStep first = train_step(ctx, a), second = train_step(ctx, b);
  EXPECT_EQ(first.z, second.z);
  EXPECT_EQ(first.local, second.local);
  EXPECT_EQ(first.grads, second.grads);
  EXPECT_EQ(a.tensor("encoder.features.layer4.0.downsample.1.running_var").to_host(ctx),
            b.tensor("encoder.features.layer4.0.downsample.1.running_var").to_host(ctx));
}

// Wrong inputs are rejected before anything runs: train mode would otherwise have counted a
// batch in every BN.
TEST(EncoderParity, RejectsMismatchedShapesBeforeRunning) {
  Context& ctx = testing::device();
  const ModelConfig cfg = ModelConfig::tiny();
  ModelWeights w(ctx, cfg);
  load_initial_state(ctx, w);
  Outputs out = empty_outputs(ctx);
  const std::int64_t B = out.z.dim(0), S = cfg.image_size;
  const auto expect_rejected = [&](const Tensor& image, Tensor& z, Tensor& local, const std::string& fragment) {
    EncoderCache cache;
    try {
      encoder_forward(ctx, w, image, BatchNormMode::Train, z, local, cache);
      ADD_FAILURE() << "accepted; expected an error mentioning " << fragment;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
    EXPECT_EQ(w.num_batches_tracked("encoder.features.bn1"), 3);
  };
  Tensor wrong_size = Tensor::zeros(ctx, {B, 3, S + 32, S + 32});
  expect_rejected(wrong_size, out.z, out.local, "image is [2, 3, 96, 96], expected [2, 3, 64, 64]");
  Tensor one_channel = Tensor::zeros(ctx, {B, 1, S, S});
  expect_rejected(one_channel, out.z, out.local, "image is [2, 1, 64, 64], expected [2, 3, 64, 64]");
  Tensor flat = Tensor::zeros(ctx, {B, 3 * S * S});
  expect_rejected(flat, out.z, out.local, "image must be a non-empty [B, 3, S, S]");
  const Tensor image = upload(ctx, "in.image");
  Tensor small_z = Tensor::empty(ctx, {B, cfg.global_dim - 1});
  expect_rejected(image, small_z, out.local, "z is");
  Tensor small_local = Tensor::empty(ctx, {B, S / 4, S / 4, cfg.local_dim});
  expect_rejected(image, out.z, small_local, "local is");
  // One image of the smallest size leaves one value per channel in layer4: no batch statistics.
  ModelConfig small = cfg;
  small.image_size = 32;
  ModelWeights ws(ctx, small);
  Tensor z1 = Tensor::empty(ctx, {1, cfg.global_dim}), local1 = Tensor::empty(ctx, {1, 16, 16, cfg.local_dim});
  EncoderCache cache;
  EXPECT_THROW(encoder_forward(ctx, ws, Tensor::zeros(ctx, {1, 3, 32, 32}), BatchNormMode::Train, z1, local1, cache),
               Error);
  EXPECT_EQ(ws.num_batches_tracked("encoder.features.bn1"), 0);

  // Backward without a forward pass or ray samples, or with gradients of the wrong shape.
  const std::int64_t rays = B * 4;
  Tensor local = Tensor::empty(ctx, {rays, cfg.local_dim});
  Tensor small_dlocal = Tensor::empty(ctx, {rays, cfg.local_dim - 1});
  EXPECT_THROW(encoder_backward_at_rays(ctx, w, EncoderCache{}, out.z, local), Error);
  encoder_forward(ctx, w, image, BatchNormMode::Eval, out.z, out.local, cache);
  EXPECT_THROW(encoder_backward_at_rays(ctx, w, cache, out.z, local), Error);
  encoder_local_at_rays(ctx, w, pixel_rays(B, 2), cache, local);
  EXPECT_THROW(encoder_backward_at_rays(ctx, w, cache, small_z, local), Error);
  EXPECT_THROW(encoder_backward_at_rays(ctx, w, cache, out.z, small_dlocal), Error);
}

}  // namespace rayonet

// The fused eval-mode decoder (core/model/decoder_inference.hpp) against the PyTorch
// reference's eval logits (tiny network, the parity fixture) and against decoder_forward in
// eval mode on the trained demo model, whose CBNs, running statistics and condition all
// matter (SPEC initialisation zeroes conv_gamma and conv_beta, which would hide a wrong fold).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>

#include "core/model/checkpoint.hpp"
#include "core/model/decoder.hpp"
#include "core/model/decoder_inference.hpp"
#include "tests/model/parity_fixture.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

using testing::fixture_tensor;
using testing::max_abs_diff;

std::size_t n(std::int64_t v) { return static_cast<std::size_t>(v); }

// Rows [begin, begin + count) of a host [rows, cols] matrix.
std::vector<float> host_rows(const std::vector<float>& v, std::int64_t cols, std::int64_t begin, std::int64_t count) {
  return std::vector<float>(v.begin() + begin * cols, v.begin() + (begin + count) * cols);
}

}  // namespace

// Each of the fixture's two images on its own, against the reference's eval logits.
// Measured: max abs error 1.4e-6 on logits of up to 4.0.
TEST(DecoderInference, MatchesReferenceEvalLogitsPerImage) {
  Context& ctx = testing::device();
  const ModelConfig cfg = ModelConfig::tiny();
  ModelWeights w(ctx, cfg);
  testing::load_fixture_state(ctx, w);
  const HostTensor& p = fixture_tensor("in.p");
  const std::int64_t B = p.shape[0], T = p.shape[1];
  const auto& local = fixture_tensor("out.eval.local_sampled").values;
  const auto& z = fixture_tensor("out.eval.z").values;
  const auto& s = fixture_tensor("in.s").values;
  const auto& want = fixture_tensor("out.eval.logits").values;

  DecoderInference dec(ctx, w);
  double worst = 0;
  for (std::int64_t b = 0; b < B; ++b) {
    dec.set_condition(Tensor::from_host(ctx, {1, cfg.global_dim}, host_rows(z, cfg.global_dim, b, 1)),
                      s[n(b)]);
    const Tensor points = Tensor::from_host(ctx, {T, 2}, host_rows(p.values, 2, b * T, T));
    const Tensor c_p = Tensor::from_host(ctx, {T, cfg.local_dim}, host_rows(local, cfg.local_dim, b * T, T));
    Tensor logits = Tensor::empty(ctx, {T, cfg.samples});
    dec.run(points, c_p, logits);
    const std::vector<float> got = logits.to_host(ctx), ref = host_rows(want, cfg.samples, b * T, T);
    worst = std::max(worst, max_abs_diff(got, ref));
    EXPECT_TRUE(testing::all_close(got, ref, 5e-6, 1e-6)) << "image " << b;
  }
  std::cout << "[decoder inference] tiny vs reference: max abs error " << worst << "\n";
}

// The shipping network with trained weights, 1000 rays (not a whole number of GEMM tiles),
// against decoder_forward in eval mode; then a second image and a smaller batch through the
// same object, as reconstruction uses it. Measured: max abs difference 1.2e-6 on logits of up
// to 3.6.
TEST(DecoderInference, MatchesEvalDecoderForwardOnTheDemoModel) {
  Context& ctx = testing::device();
  const std::string path = std::string(RAYONET_SOURCE_DIR) + "/models/rayonet-demo.safetensors";
  const ModelConfig cfg = checkpoint_config(path);
  ModelWeights w(ctx, cfg);
  load_checkpoint(ctx, path, w);
  DecoderInference dec(ctx, w);
  for (const auto& [seed, R, s] : {std::tuple<int, std::int64_t, float>{1, 1000, 1.5f}, {2, 333, 1.2f}}) {
    const Tensor points = Tensor::from_host(ctx, {R, 2}, testing::random_vector(n(R * 2), seed, 0.0f, 1.0f));
    // C_p is L2-normalised: values of size about 1 / sqrt(local_dim).
    const Tensor c_p = Tensor::from_host(
        ctx, {R, cfg.local_dim}, testing::random_vector(n(R * cfg.local_dim), seed + 10, -0.12f, 0.12f));
    const Tensor z = Tensor::from_host(ctx, {1, cfg.global_dim},
                                       testing::random_vector(n(cfg.global_dim), seed + 20, 0.0f, 2.0f));
    const Tensor scale = Tensor::from_host(ctx, {1}, {s});
    Tensor want = Tensor::empty(ctx, {R, cfg.samples}), got = Tensor::empty(ctx, {R, cfg.samples});
    DecoderCache cache;
    decoder_forward(ctx, w, DecoderInputs{points, c_p, z, scale}, BatchNormMode::Eval, want, cache);
    dec.set_condition(z, s);
    dec.run(points, c_p, got);
    const std::vector<float> g = got.to_host(ctx), r = want.to_host(ctx);
    double biggest = 0;
    for (float v : r) biggest = std::max(biggest, static_cast<double>(std::fabs(v)));
    std::cout << "[decoder inference] demo model, " << R << " rays: max abs difference " << max_abs_diff(g, r)
              << " (max |logit| " << biggest << ")\n";
    ASSERT_GT(biggest, 1.0);  // the comparison means something only if the logits do
    EXPECT_TRUE(testing::all_close(g, r, 1e-4, 1e-5));
  }
}

// Skipping the zero blocks of the ReLU activations drops only terms that are exactly zero and
// keeps the order of the others, so the logits are bitwise those of the dense products. The
// demo model's activations are 50-80% zero blocks, so most terms are skipped here.
TEST(DecoderInference, SkippingZeroBlocksGivesBitwiseTheDenseLogits) {
  Context& ctx = testing::device();
  const std::string path = std::string(RAYONET_SOURCE_DIR) + "/models/rayonet-demo.safetensors";
  const ModelConfig cfg = checkpoint_config(path);
  ModelWeights w(ctx, cfg);
  load_checkpoint(ctx, path, w);
  DecoderInference sparse(ctx, w), dense(ctx, w);
  dense.set_skip_zeros(false);
  const std::int64_t R = 997;
  const Tensor points = Tensor::from_host(ctx, {R, 2}, testing::random_vector(n(R * 2), 5, 0.0f, 1.0f));
  const Tensor c_p =
      Tensor::from_host(ctx, {R, cfg.local_dim}, testing::random_vector(n(R * cfg.local_dim), 6, -0.12f, 0.12f));
  const Tensor z =
      Tensor::from_host(ctx, {1, cfg.global_dim}, testing::random_vector(n(cfg.global_dim), 7, 0.0f, 2.0f));
  Tensor a = Tensor::empty(ctx, {R, cfg.samples}), b = Tensor::empty(ctx, {R, cfg.samples});
  sparse.set_condition(z, 1.5f);
  dense.set_condition(z, 1.5f);
  sparse.run(points, c_p, a);
  dense.run(points, c_p, b);
  const std::vector<float> got = a.to_host(ctx), want = b.to_host(ctx);
  ASSERT_EQ(got.size(), want.size());
  EXPECT_EQ(0, std::memcmp(got.data(), want.data(), got.size() * sizeof(float)));
  EXPECT_GT(max_abs_diff(want, std::vector<float>(want.size(), 0.0f)), 1.0);

  // The counts: every product's dense FLOPs (2 R K N summed over the 18 products), of which the
  // skipping does a part and the dense products all.
  DecoderInference::SkipCounts sc, dc;
  sparse.count_skips(&sc);
  dense.count_skips(&dc);
  sparse.run(points, c_p, a);
  dense.run(points, c_p, b);
  const ModelConfig& m = cfg;
  const double H = static_cast<double>(m.hidden_dim), per_ray = 2.0 * (2 * m.mixer_in() * H + H * H +
                                                                       (m.mixer_blocks - 1) * 2 * H * H +
                                                                       m.decoder_blocks * 2 * H * H + H * m.samples);
  EXPECT_DOUBLE_EQ(sc.dense_flops, per_ray * static_cast<double>(R));
  EXPECT_DOUBLE_EQ(dc.done_flops, dc.dense_flops);
  EXPECT_GT(sc.done_flops, 0.1 * sc.dense_flops);
  EXPECT_LT(sc.done_flops, 0.9 * sc.dense_flops);  // the demo model's activations are mostly zero blocks

  // The probabilities output is the sigmoid of those logits.
  Tensor p = Tensor::empty(ctx, {R, cfg.samples});
  sparse.run(points, c_p, p, DecoderInference::Output::Probabilities);
  std::vector<double> sigmoid;
  for (float v : want) sigmoid.push_back(1.0 / (1.0 + std::exp(-static_cast<double>(v))));
  EXPECT_TRUE(testing::all_close(p.to_host(ctx), sigmoid, 1e-6, 1e-6));
}

TEST(DecoderInference, RejectsRunBeforeConditionAndMismatchedShapes) {
  Context& ctx = testing::device();
  const ModelConfig cfg = ModelConfig::tiny();
  ModelWeights w(ctx, cfg);
  w.initialize(ctx, 3);
  DecoderInference dec(ctx, w);
  const std::int64_t R = 10;
  const Tensor points = Tensor::zeros(ctx, {R, 2}), c_p = Tensor::zeros(ctx, {R, cfg.local_dim});
  Tensor logits = Tensor::empty(ctx, {R, cfg.samples});
  EXPECT_THROW(dec.run(points, c_p, logits), Error);
  EXPECT_THROW(dec.set_condition(Tensor::zeros(ctx, {2, cfg.global_dim}), 1.5f), Error);
  dec.set_condition(Tensor::zeros(ctx, {1, cfg.global_dim}), 1.5f);
  Tensor wrong = Tensor::empty(ctx, {R + 1, cfg.samples});
  EXPECT_THROW(dec.run(points, c_p, wrong), Error);
  EXPECT_THROW(dec.run(points, Tensor::zeros(ctx, {R, cfg.local_dim + 1}), logits), Error);
  dec.run(points, c_p, logits);
  for (float v : logits.to_host(ctx)) EXPECT_TRUE(std::isfinite(v));
}

}  // namespace rayonet

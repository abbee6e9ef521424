// EncoderInference (core/model/encoder_inference.hpp): the eval-mode encoder with its batch
// norms folded into the convolutions, against the PyTorch reference's eval outputs on the tiny
// fixture and against encoder_forward in eval mode on the shipped model at its full size.
#include <algorithm>
#include <cmath>
#include <iostream>

#include "core/io/image.hpp"
#include "core/model/checkpoint.hpp"
#include "core/model/encoder.hpp"
#include "core/model/encoder_inference.hpp"
#include "tests/model/parity_fixture.hpp"
#include "tests/testing.hpp"

namespace rayonet {

using testing::max_abs;
using testing::max_abs_diff;

// The fixture's weights have running statistics from three train-mode batches, so every
// fold changes its conv. Tolerances as encoder_forward's eval parity test (EncoderParity).
TEST(EncoderInference, MatchesReferenceEvalOutputs) {
  Context& ctx = testing::device();
  const ModelConfig cfg = ModelConfig::tiny();
  ModelWeights w(ctx, cfg);
  testing::load_fixture_state(ctx, w);
  const HostTensor& image = testing::fixture_tensor("in.image");
  const std::int64_t B = image.shape[0], half = cfg.image_size / 2;
  Tensor z = Tensor::empty(ctx, {B, cfg.global_dim}), local = Tensor::empty(ctx, {B, half, half, cfg.local_dim});
  EncoderInference encoder(ctx, w);
  encoder.run(Tensor::from_host(ctx, image.shape, image.values), z, local);

  const HostTensor& want_local = testing::fixture_tensor("out.eval.local");
  const std::vector<float> want_z = testing::fixture_tensor("out.eval.z").values,
                           want_map = testing::channels_last(want_local.values, B, cfg.local_dim, half, half);
  const std::vector<float> got_z = z.to_host(ctx), got_map = local.to_host(ctx);
  std::cout << "[encoder inference] tiny vs reference: z " << max_abs_diff(got_z, want_z) << " (of up to "
            << max_abs(want_z) << "), local " << max_abs_diff(got_map, want_map) << " (of up to "
            << max_abs(want_map) << ")\n";
  EXPECT_TRUE(testing::all_close(got_z, want_z, 3e-6, 1e-6));
  EXPECT_TRUE(testing::all_close(got_map, want_map, 3e-6, 1e-6));
}

// The network reconstruction runs, at 224 px, on a real image: the folded encoder against the
// unfolded one in eval mode (both float32; folding moves each product's rounding).
TEST(EncoderInference, MatchesEvalEncoderForwardOnTheDemoModel) {
  Context& ctx = testing::device();
  const std::string path = std::string(RAYONET_SOURCE_DIR) + "/models/rayonet-demo.safetensors";
  const ModelConfig cfg = checkpoint_config(path);
  ModelWeights w(ctx, cfg);
  load_checkpoint(ctx, path, w);
  const std::int64_t S = cfg.image_size, half = S / 2;
  const Tensor image = Tensor::from_host(
      ctx, {1, 3, S, S},
      to_planar_rgb(read_image(std::string(RAYONET_SOURCE_DIR) + "/examples/images/chair.png", static_cast<int>(S))));
  Tensor want_z = Tensor::empty(ctx, {1, cfg.global_dim}), want_local = Tensor::empty(ctx, {1, half, half, cfg.local_dim});
  EncoderCache cache;
  encoder_forward(ctx, w, image, BatchNormMode::Eval, want_z, want_local, cache);
  Tensor z = Tensor::empty(ctx, want_z.shape()), local = Tensor::empty(ctx, want_local.shape());
  EncoderInference encoder(ctx, w);
  encoder.run(image, z, local);

  const std::vector<float> gz = z.to_host(ctx), rz = want_z.to_host(ctx), gl = local.to_host(ctx),
                           rl = want_local.to_host(ctx);
  std::cout << "[encoder inference] demo model: z " << max_abs_diff(gz, rz) << " (of up to " << max_abs(rz)
            << "), local " << max_abs_diff(gl, rl) << " (of up to " << max_abs(rl) << ")\n";
  ASSERT_GT(max_abs(rl), 0.1);  // the comparison means something only if the map does
  EXPECT_TRUE(testing::all_close(gz, rz, 1e-4, 1e-4));
  EXPECT_TRUE(testing::all_close(gl, rl, 1e-4, 1e-4));
}

TEST(EncoderInference, RejectsMismatchedShapes) {
  Context& ctx = testing::device();
  const ModelConfig cfg = ModelConfig::tiny();
  ModelWeights w(ctx, cfg);
  w.initialize(ctx, 1);
  EncoderInference encoder(ctx, w);
  const std::int64_t S = cfg.image_size, half = S / 2;
  Tensor image = Tensor::zeros(ctx, {1, 3, S, S}), z = Tensor::empty(ctx, {1, cfg.global_dim});
  Tensor local = Tensor::empty(ctx, {1, half, half, cfg.local_dim});
  Tensor nchw_local = Tensor::empty(ctx, {1, cfg.local_dim, half, half}), wide_z = Tensor::empty(ctx, {1, cfg.global_dim + 1});
  EXPECT_THROW(encoder.run(Tensor::zeros(ctx, {1, 3, S / 2, S / 2}), z, local), Error);
  EXPECT_THROW(encoder.run(image.view({3, S, S}), z, local), Error);
  EXPECT_THROW(encoder.run(image, wide_z, local), Error);
  EXPECT_THROW(encoder.run(image, z, nchw_local), Error);
}

}  // namespace rayonet

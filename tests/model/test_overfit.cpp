// Training works end to end on the device: Adam on one fixed batch drives the loss down.
#include <iostream>

#include "core/io/safetensors.hpp"
#include "core/model/rayonet.hpp"
#include "core/ops/adam.hpp"
#include "core/ops/loss.hpp"
#include "tests/testing.hpp"

namespace rayonet {

TEST(RayONetTraining, AdamOverfitsOneBatchTenfold) {
  Context& ctx = testing::device();
  const ModelConfig config = ModelConfig::tiny();
  RayONet net(ctx, config);
  net.weights().initialize(ctx, 1);

  // Two images of smooth colour ramps, 32 rays each; the occupancy is a slab in depth whose
  // position depends on the ray, so the network has to use p and the image.
  const std::int64_t b = 2, t = 32, s = config.image_size, m = config.samples;
  std::vector<float> image(static_cast<std::size_t>(b * 3 * s * s)), points, scales = {1.3f, 1.7f}, occ;
  for (std::size_t i = 0; i < image.size(); ++i) image[i] = static_cast<float>((i * 7919 % 1000) / 1000.0);
  const auto uv = testing::random_vector(static_cast<std::size_t>(b * t * 2), 5, 0.0f, 1.0f);
  points.assign(uv.begin(), uv.end());
  for (std::int64_t r = 0; r < b * t; ++r)
    for (std::int64_t k = 0; k < m; ++k) {
      const float u = points[static_cast<std::size_t>(2 * r)];
      occ.push_back(k >= 2 + static_cast<int>(u * 3) && k < 6 ? 1.0f : 0.0f);
    }
  const RayBatch batch = RayBatch::from_host(ctx, s, image, points, scales);
  Tensor targets = Tensor::from_host(ctx, {b * t, m}, occ);

  Tensor params = net.weights().flat_params(), grads = net.weights().flat_grads();
  Tensor adam_m = Tensor::zeros(ctx, params.shape()), adam_v = Tensor::zeros(ctx, params.shape());
  Tensor loss = Tensor::empty(ctx, {1}), dlogits = Tensor::empty(ctx, {b * t, m});
  AdamConfig adam;
  adam.lr = 1e-3;
  float first = 0, last = 0;
  const int steps = 300;
  for (int step = 1; step <= steps; ++step) {
    Tensor logits = net.forward(batch, BatchNormMode::Train);
    bce_with_logits_forward(ctx, logits, targets, loss);
    bce_with_logits_backward(ctx, logits, targets, 1.0f, dlogits);
    net.backward(dlogits);
    adam_step(ctx, params, grads, adam_m, adam_v, step, adam);
    if (step == 1) first = loss.to_host(ctx)[0];
    if (step == steps) last = loss.to_host(ctx)[0];
  }
  std::cout << "loss: step 1 " << first << ", step " << steps << " " << last << " (" << first / last << "x lower)\n";
  EXPECT_TRUE(std::isfinite(last));
  EXPECT_LT(last, first / 10) << "from " << first << " to " << last;
}

}  // namespace rayonet

#include <cmath>

#include "core/inference/reconstruct.hpp"
#include "tests/geometry/mesh_checks.hpp"
#include "tests/model/parity_fixture.hpp"
#include "tests/testing.hpp"

namespace rayonet {

// Streaming the rays in small batches gives what one whole-image forward gives: the decoder
// is per-ray in eval mode, so batching must not change any probability.
TEST(Reconstruct, BatchedRaysMatchOneForwardAndTheMeshIsClosed) {
  Context& ctx = testing::device();
  RayONet net(ctx, ModelConfig::tiny());
  testing::load_fixture_state(ctx, net.weights());
  InferenceNetwork inference(ctx, net);
  const ModelConfig& c = net.config();
  const auto& image_both = testing::fixture_tensor("in.image").values;  // two images; take the first
  const std::vector<float> image(image_both.begin(), image_both.begin() + 3 * c.image_size * c.image_size);

  ReconstructOptions options;
  options.resolution = 9;
  options.grid_size = 12;
  options.ray_batch = 7;  // no divisor of 81: the last batch is partial
  options.threshold = 0.5f;
  std::int64_t calls = 0, last = 0;
  const Reconstruction r = reconstruct(ctx, inference, image, options, [&](std::int64_t done, std::int64_t total) {
    ++calls;
    last = done;
    EXPECT_EQ(total, 81);
  });
  EXPECT_EQ(calls, 12);
  EXPECT_EQ(last, 81);
  ASSERT_EQ(r.probabilities.size(), 81u * static_cast<std::size_t>(c.samples));

  std::vector<float> points;
  for (int v = 0; v < 9; ++v)
    for (int u = 0; u < 9; ++u) {
      points.push_back(u / 8.0f);
      points.push_back(v / 8.0f);
    }
  const RayBatch batch = RayBatch::from_host(ctx, c.image_size, image, points, {c.default_scale});
  const auto logits = net.forward(batch, BatchNormMode::Eval).to_host(ctx);
  std::vector<double> want(logits.size());
  for (std::size_t i = 0; i < logits.size(); ++i) want[i] = 1.0 / (1.0 + std::exp(-static_cast<double>(logits[i])));
  EXPECT_TRUE(testing::all_close(r.probabilities, want, 1e-6, 1e-6));

  if (!r.mesh.empty()) {
    EXPECT_TRUE(testing::closed_oriented_manifold(r.mesh));
  }
}

TEST(Reconstruct, RejectsBadInputs) {
  Context& ctx = testing::device();
  RayONet net(ctx, ModelConfig::tiny());
  net.weights().initialize(ctx, 1);
  InferenceNetwork inference(ctx, net);
  EXPECT_THROW(reconstruct(ctx, inference, std::vector<float>(10)), Error);
  const std::vector<float> image(3 * 64 * 64, 0.5f);
  ReconstructOptions bad;
  bad.resolution = 1;
  EXPECT_THROW(reconstruct(ctx, inference, image, bad), Error);
  bad = {};
  bad.threshold = 1.5f;
  EXPECT_THROW(reconstruct(ctx, inference, image, bad), Error);
}

}  // namespace rayonet

// The programs prebuilt for the network cover what its passes build: after prebuild, an
// inference pass of the bundled model compiles and loads nothing more, with the CPU profile
// and with the GPU profile (whose GEMM, batch-norm and reduction options differ).
#include "core/inference/reconstruct.hpp"
#include "core/model/checkpoint.hpp"
#include "core/model/network_programs.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

void expect_inference_builds_nothing_past_the_list(Context& ctx) {
  const std::string model = std::string(RAYONET_SOURCE_DIR) + "/models/rayonet-demo.safetensors";
  RayONet net(ctx, checkpoint_config(model));
  load_checkpoint(ctx, model, net.weights());
  ctx.programs().prebuild(inference_programs(ctx.profile()));
  const ProgramCacheStats before = ctx.programs().stats();
  InferenceNetwork inference(ctx, net);

  const int size = net.config().image_size;
  std::vector<float> image(static_cast<std::size_t>(3 * size * size));
  for (std::size_t i = 0; i < image.size(); ++i) image[i] = static_cast<float>(i % 7) / 7.0f;
  ReconstructOptions options;
  options.resolution = 16;
  const std::vector<float> probabilities = query_frustum(ctx, inference, image, options);
  EXPECT_EQ(probabilities.size(), static_cast<std::size_t>(16 * 16 * net.config().samples));

  const ProgramCacheStats after = ctx.programs().stats();
  EXPECT_EQ(after.builds, before.builds) << "the inference pass compiled a program inference_programs() lacks";
  EXPECT_EQ(after.disk_hits, before.disk_hits) << "the inference pass loaded a program inference_programs() lacks";
}

}  // namespace

TEST(NetworkPrograms, InferenceBuildsNothingPastThePrebuiltList) {
  Context ctx;
  ctx.set_profile(cpu_profile(ctx.device()));
  expect_inference_builds_nothing_past_the_list(ctx);
}

TEST(NetworkPrograms, InferenceBuildsNothingPastThePrebuiltListWithTheGpuProfile) {
  Context ctx;
  ctx.set_profile(gpu_profile(ctx.device()));
  expect_inference_builds_nothing_past_the_list(ctx);
}

}  // namespace rayonet

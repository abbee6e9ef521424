// Run by tests/reference/test_converter.sh with RAYONET_ENCODER_INIT pointing at the encoder
// init `rayonet import --encoder-init` made of a torchvision-layout ResNet at the tiny config's
// widths; skipped when the variable is unset.
#include <cstdlib>

#include "core/model/checkpoint.hpp"
#include "tests/testing.hpp"

namespace rayonet {

TEST(EncoderInit, LoadsAnImportedTorchvisionResNet) {
  const char* path = std::getenv("RAYONET_ENCODER_INIT");
  if (!path) GTEST_SKIP() << "RAYONET_ENCODER_INIT is not set (run tests/reference/test_converter.sh)";
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig::tiny());
  w.initialize(ctx, 1);
  const auto head_before = w.tensor("encoder.fc.weight").to_host(ctx);
  load_encoder_init(ctx, path, w);
  const TensorFile file = load_safetensors(path);
  int trunk = 0;
  for (const auto& spec : w.specs()) {
    if (spec.name.rfind("encoder.features.", 0) != 0) continue;
    const HostTensor* t = file.find(spec.name);
    ASSERT_NE(t, nullptr) << spec.name;
    if (spec.kind == ParamKind::NumBatchesTracked) continue;
    EXPECT_EQ(w.tensor(spec.name).to_host(ctx), t->values) << spec.name;
    ++trunk;
  }
  EXPECT_EQ(trunk, 100);  // 20 convolutions + 20 BatchNorms x 4 tensors
  EXPECT_EQ(w.tensor("encoder.fc.weight").to_host(ctx), head_before);  // the head is not touched

  ModelWeights wide(ctx, ModelConfig{});
  EXPECT_THROW(load_encoder_init(ctx, path, wide), Error);  // other widths
}

}  // namespace rayonet

// PyTorch checkpoints into the model: an Occupancy Networks checkpoint that torch.save wrote
// (tests/reference/make_torch_fixtures.py) runs the network exactly as the same weights read
// from safetensors do, its problems are named, and a torchvision ResNet state dict becomes the
// encoder init.
#include <cmath>

#include "core/model/checkpoint.hpp"
#include "core/model/rayonet.hpp"
#include "core/model/torch_import.hpp"
#include "tests/model/parity_fixture.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

using testing::error_of;

const std::string kDir = std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/torch/";

// Eval-mode occupancy probabilities of the tiny network with `state` on the parity fixture's inputs.
std::vector<float> probabilities(Context& ctx, const TensorFile& state) {
  const ModelConfig config = ModelConfig::tiny();
  RayONet net(ctx, config);
  net.weights().load_tensor_file(ctx, state);
  const RayBatch batch =
      RayBatch::from_host(ctx, config.image_size, testing::fixture_tensor("in.image").values,
                          testing::fixture_tensor("in.p").values, testing::fixture_tensor("in.s").values);
  std::vector<float> p = net.forward(batch, BatchNormMode::Eval).to_host(ctx);
  for (float& x : p) x = 1.0f / (1.0f + std::exp(-x));
  return p;
}

}  // namespace

TEST(TorchImport, CheckpointGivesTheProbabilitiesOfTheSameWeights) {
  Context& ctx = testing::device();
  const std::vector<float> want = probabilities(ctx, load_safetensors(kDir + "tiny_state_dict.safetensors"));
  for (const std::string name : {"tiny_occnet.pt", "tiny_occnet_legacy.pt"}) {
    SCOPED_TRACE(name);
    const TensorFile state = torch_state_dict(read_torch_checkpoint(kDir + name));
    check_state_dict(state, ModelConfig::tiny(), name);  // integer BatchNorm counters included
    EXPECT_EQ(probabilities(ctx, state), want);
  }
}

TEST(TorchImport, NamesMissingUnexpectedAndMisshapedTensors) {
  TensorFile state = torch_state_dict(read_torch_checkpoint(kDir + "tiny_occnet.pt"));
  const std::string other = error_of([&] { check_state_dict(state, ModelConfig{}, "'tiny_occnet.pt'"); });
  EXPECT_NE(other.find("'tiny_occnet.pt' does not match the model config"), std::string::npos) << other;
  EXPECT_NE(other.find("mis-shaped"), std::string::npos) << other;
  EXPECT_NE(other.find("encoder.features.conv1.weight ([8, 3, 7, 7], expected [64, 3, 7, 7])"), std::string::npos)
      << other;

  const std::string dropped = state.tensors.front().name;
  state.tensors.erase(state.tensors.begin());
  state.tensors.push_back({"decoder.extra.weight", DType::F32, {1}, {0.0f}, {}});
  const std::string message = error_of([&] { check_state_dict(state, ModelConfig::tiny(), "'edited'"); });
  EXPECT_NE(message.find("missing 1: " + dropped), std::string::npos) << message;
  EXPECT_NE(message.find("unexpected 1: decoder.extra.weight"), std::string::npos) << message;
  EXPECT_EQ(message.find("mis-shaped"), std::string::npos) << message;
}

TEST(TorchImport, PicksTheStateDictAndStripsDataParallelPrefixes) {
  const TensorFile parallel = torch_state_dict(read_torch_checkpoint(kDir + "dataparallel.pt"));
  ASSERT_EQ(parallel.tensors.size(), 2u);
  EXPECT_EQ(parallel.tensors[0].name, "fc.weight");
  EXPECT_EQ(parallel.tensors[1].name, "bn.num_batches_tracked");
  EXPECT_EQ(parallel.tensors[1].ints, std::vector<std::int64_t>{4});

  const TorchCheckpoint ckpt = read_torch_checkpoint(kDir + "tiny_occnet.pt");
  EXPECT_EQ(torch_state_dict(ckpt, "model").tensors.size(), torch_state_dict(ckpt).tensors.size());
  EXPECT_NE(error_of([&] { torch_state_dict(ckpt, "state_dict"); }).find("has no top-level entry 'state_dict'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { torch_state_dict(ckpt, "epoch_it"); }).find("a state_dict is expected, found int 12"),
            std::string::npos);
}

TEST(TorchImport, TorchvisionResNetBecomesTheEncoderInit) {
  // fp16 at the tiny config's widths (a real ResNet-18 is 45 MB); fc.* is dropped.
  const TensorFile state = torch_state_dict(read_torch_checkpoint(kDir + "resnet_tiny_fp16.pth"));
  EXPECT_TRUE(is_torchvision_resnet(state));
  const TensorFile trunk = torchvision_encoder_init(state, ModelConfig::tiny(), "resnet");
  const TensorFile want = load_safetensors(kDir + "resnet_tiny_encoder.safetensors");
  ASSERT_EQ(trunk.tensors.size(), want.tensors.size());
  for (const HostTensor& w : want.tensors) {
    const HostTensor* t = trunk.find(w.name);
    ASSERT_NE(t, nullptr) << w.name;
    EXPECT_EQ(t->shape, w.shape) << w.name;
    EXPECT_EQ(t->values, w.values) << w.name;
    EXPECT_EQ(t->ints, w.ints) << w.name;
  }
  Context& ctx = testing::device();
  ModelWeights weights(ctx, ModelConfig::tiny());
  save_safetensors(::testing::TempDir() + "encoder_init.safetensors", trunk);
  load_encoder_init(ctx, ::testing::TempDir() + "encoder_init.safetensors", weights);
  EXPECT_EQ(weights.tensor("encoder.features.layer4.1.conv2.weight").to_host(ctx),
            want.find("encoder.features.layer4.1.conv2.weight")->values);

  const std::string wide = error_of([&] { torchvision_encoder_init(state, ModelConfig{}, "'resnet'"); });
  EXPECT_NE(wide.find("mis-shaped 100"), std::string::npos) << wide;  // every trunk tensor but the 20 counters
  const TensorFile model = torch_state_dict(read_torch_checkpoint(kDir + "tiny_occnet.pt"));
  EXPECT_FALSE(is_torchvision_resnet(model));
  const std::string not_resnet = error_of([&] { torchvision_encoder_init(model, ModelConfig::tiny(), "'m'"); });
  EXPECT_NE(not_resnet.find("not a torchvision ResNet"), std::string::npos) << not_resnet;
}

}  // namespace rayonet

#include <cmath>
#include <numeric>

#include "core/model/weights.hpp"
#include "tests/model/parity_fixture.hpp"
#include "tests/testing.hpp"

namespace rayonet {

using testing::fixture_state_dict;

TEST(ModelWeights, ViewsTileTheFlatBuffers) {
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig::tiny());
  EXPECT_EQ(w.trainable_count(), count_trainable(w.specs()));
  std::int64_t next = 0;
  for (const auto& s : w.specs()) {
    if (!s.trainable()) continue;
    EXPECT_EQ(static_cast<std::int64_t>(w.tensor(s.name).buffer().offset()), next) << s.name;
    EXPECT_EQ(w.grad(s.name).buffer().offset(), w.tensor(s.name).buffer().offset()) << s.name;
    next += s.numel();
  }
  EXPECT_EQ(next, w.flat_params().numel());
  EXPECT_THROW(w.tensor("decoder.nonexistent.weight"), Error);
  EXPECT_THROW(w.grad("decoder.bn.bn.running_mean"), Error);  // a statistic has no gradient
}

TEST(ModelWeights, InitialisationFollowsSpecAndIsSeeded) {
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig{});
  w.initialize(ctx, 7);
  const auto conv = w.tensor("encoder.features.layer3.0.conv1.weight").to_host(ctx);  // fan_out 256*9
  double mean = 0, sq = 0;
  for (float x : conv) mean += x;
  mean /= static_cast<double>(conv.size());
  for (float x : conv) sq += (x - mean) * (x - mean);
  const double std = std::sqrt(sq / static_cast<double>(conv.size()));
  EXPECT_NEAR(std, std::sqrt(2.0 / (256 * 9)), 0.03 * std::sqrt(2.0 / (256 * 9)));
  EXPECT_NEAR(mean, 0.0, 0.05 * std);

  const auto fc = w.tensor("decoder.fc_geo1.fc_0.weight").to_host(ctx);  // U(-1/sqrt(258), 1/sqrt(258))
  const float bound = static_cast<float>(1.0 / std::sqrt(258.0));
  float lo = 1, hi = -1;
  for (float x : fc) {
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  EXPECT_GE(lo, -bound);
  EXPECT_LE(hi, bound);
  EXPECT_LT(lo, -0.99f * bound);
  EXPECT_GT(hi, 0.99f * bound);

  for (const char* zero : {"decoder.fc_geo2.fc_1.weight", "decoder.block3.fc_1.weight",
                           "decoder.block0.bn_0.conv_gamma.weight", "decoder.bn.conv_beta.bias"})
    EXPECT_EQ(w.tensor(zero).to_host(ctx), std::vector<float>(static_cast<std::size_t>(w.tensor(zero).numel()), 0.0f))
        << zero;
  EXPECT_EQ(w.tensor("decoder.block1.bn_1.conv_gamma.bias").to_host(ctx), std::vector<float>(256, 1.0f));
  EXPECT_EQ(w.tensor("encoder.features.bn1.running_var").to_host(ctx), std::vector<float>(64, 1.0f));

  ModelWeights again(ctx, ModelConfig{}), other(ctx, ModelConfig{});
  again.initialize(ctx, 7);
  other.initialize(ctx, 8);
  EXPECT_EQ(again.flat_params().to_host(ctx), w.flat_params().to_host(ctx));
  EXPECT_NE(other.flat_params().to_host(ctx), w.flat_params().to_host(ctx));
}

TEST(ModelWeights, StateDictRoundTripsThroughSafetensors) {
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig::tiny());
  w.load_tensor_file(ctx, fixture_state_dict());
  EXPECT_EQ(w.num_batches_tracked("encoder.features.bn1"), 3);
  const TensorFile ref = fixture_state_dict();
  EXPECT_EQ(w.tensor("decoder.fc_out.bias").to_host(ctx), ref.find("decoder.fc_out.bias")->values);

  const std::string path = ::testing::TempDir() + "/rayonet-weights-" + std::to_string(::getpid()) + ".safetensors";
  save_safetensors(path, w.to_tensor_file(ctx));
  ModelWeights back(ctx, ModelConfig::tiny());
  back.load_tensor_file(ctx, load_safetensors(path));
  EXPECT_EQ(back.flat_params().to_host(ctx), w.flat_params().to_host(ctx));
  EXPECT_EQ(back.tensor("decoder.bn.bn.running_var").to_host(ctx), ref.find("decoder.bn.bn.running_var")->values);
  EXPECT_EQ(back.num_batches_tracked("decoder.block1.bn_0.bn"), 3);
  std::remove(path.c_str());
}

// A model for inference has no gradient buffer, loads and saves the same state_dict, and says
// so when asked for a gradient.
TEST(ModelWeights, WithoutGradientsLoadsTheSameTensors) {
  Context& ctx = testing::device();
  ModelWeights kept(ctx, ModelConfig::tiny());
  ModelWeights none(ctx, ModelConfig::tiny(), Gradients::None);
  EXPECT_TRUE(kept.has_gradients());
  EXPECT_FALSE(none.has_gradients());
  EXPECT_TRUE(none.flat_grads().empty());
  EXPECT_EQ(none.trainable_count(), kept.trainable_count());
  kept.load_tensor_file(ctx, fixture_state_dict());
  none.load_tensor_file(ctx, fixture_state_dict());
  EXPECT_EQ(none.flat_params().to_host(ctx), kept.flat_params().to_host(ctx));
  EXPECT_EQ(none.flat_stats().to_host(ctx), kept.flat_stats().to_host(ctx));
  none.initialize(ctx, 7);
  kept.initialize(ctx, 7);
  EXPECT_EQ(none.flat_params().to_host(ctx), kept.flat_params().to_host(ctx));
  const std::string message = testing::error_of([&] { none.grad("decoder.fc_out.bias"); });
  EXPECT_NE(message.find("without gradients"), std::string::npos) << message;
}

TEST(ModelWeights, MismatchedStateDictIsRejectedWithoutChanges) {
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig::tiny());
  w.initialize(ctx, 1);
  const auto before = w.flat_params().to_host(ctx);
  const auto expect_rejected = [&](TensorFile f, const std::string& fragment) {
    try {
      w.load_tensor_file(ctx, f);
      ADD_FAILURE() << "accepted; expected an error mentioning " << fragment;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
    EXPECT_EQ(w.flat_params().to_host(ctx), before);
  };
  TensorFile missing = fixture_state_dict();
  missing.tensors.erase(missing.tensors.begin() + 5);
  expect_rejected(missing, "missing tensor");
  TensorFile wrong_shape = fixture_state_dict();
  for (auto& t : wrong_shape.tensors)
    if (t.name == "decoder.fc_out.weight") t.shape = {t.shape[0], t.shape[1] * t.shape[2]};
  expect_rejected(wrong_shape, "decoder.fc_out.weight has shape");
  TensorFile extra = fixture_state_dict();
  extra.tensors.push_back({"decoder.extra.weight", DType::F32, {1}, {0}, {}});
  expect_rejected(extra, "unexpected tensor decoder.extra.weight");
  TensorFile nan = fixture_state_dict();
  for (auto& t : nan.tensors)
    if (t.name == "encoder.conv_local.bias") t.values[3] = std::nanf("");
  expect_rejected(nan, "non-finite");
  // Weights from another configuration.
  ModelWeights big(ctx, ModelConfig{});
  EXPECT_THROW(big.load_tensor_file(ctx, fixture_state_dict()), Error);
}

}  // namespace rayonet

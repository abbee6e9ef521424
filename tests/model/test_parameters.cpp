#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "core/model/parameters.hpp"
#include "runtime/error.hpp"

namespace rayonet {

static std::map<std::string, std::int64_t> count_by_module(const std::vector<ParamSpec>& specs) {
  std::map<std::string, std::int64_t> n;
  for (const auto& s : specs)
    if (s.trainable()) n[s.module] += s.numel();
  return n;
}

// The counts SPEC.md derives from the reference layers.
TEST(ModelParameters, DefaultConfigHasTheReferenceCounts) {
  const auto specs = model_parameters(ModelConfig{});
  const auto by_module = count_by_module(specs);
  EXPECT_EQ(by_module.at("encoder.features"), 11176512);
  EXPECT_EQ(by_module.at("encoder.features") + by_module.at("encoder"), 11504960);
  EXPECT_EQ(by_module.at("mixer"), 461312);
  EXPECT_EQ(by_module.at("decoder"), 2143872);
  EXPECT_EQ(count_trainable(specs), 14110144);
}

TEST(ModelParameters, NamesAndShapesFollowTheReferenceStateDict) {
  const auto specs = model_parameters(ModelConfig{});
  std::map<std::string, Shape> shape;
  std::set<std::string> names;
  for (const auto& s : specs) {
    EXPECT_TRUE(names.insert(s.name).second) << "duplicate " << s.name;
    shape[s.name] = s.shape;
  }
  EXPECT_EQ(shape.at("encoder.features.conv1.weight"), (Shape{64, 3, 7, 7}));
  EXPECT_EQ(shape.at("encoder.features.layer1.0.conv1.weight"), (Shape{64, 64, 3, 3}));
  EXPECT_EQ(shape.at("encoder.features.layer2.0.downsample.0.weight"), (Shape{128, 64, 1, 1}));
  EXPECT_EQ(shape.at("encoder.features.layer4.1.bn2.running_var"), (Shape{512}));
  EXPECT_EQ(shape.at("encoder.features.bn1.num_batches_tracked"), (Shape{}));
  EXPECT_EQ(shape.at("encoder.fc.weight"), (Shape{256, 512}));
  EXPECT_EQ(shape.at("encoder.fc_global.weight"), (Shape{256, 256}));
  EXPECT_EQ(shape.at("encoder.conv_local.weight"), (Shape{256, 512, 1, 1}));
  EXPECT_EQ(shape.at("decoder.fc_geo1.fc_0.weight"), (Shape{256, 258}));
  EXPECT_EQ(shape.at("decoder.fc_geo1.shortcut.weight"), (Shape{256, 258}));
  EXPECT_EQ(shape.count("decoder.fc_geo1.shortcut.bias"), 0u);
  EXPECT_EQ(shape.count("decoder.fc_geo2.shortcut.weight"), 0u);  // identity when in == out
  EXPECT_EQ(shape.at("decoder.block0.bn_0.conv_gamma.weight"), (Shape{256, 257, 1}));
  EXPECT_EQ(shape.at("decoder.block4.bn_1.bn.running_mean"), (Shape{256}));
  EXPECT_EQ(shape.count("decoder.block0.bn_0.bn.weight"), 0u);  // non-affine
  EXPECT_EQ(shape.at("decoder.block0.fc_1.weight"), (Shape{256, 256, 1}));
  EXPECT_EQ(shape.at("decoder.bn.conv_beta.bias"), (Shape{256}));
  EXPECT_EQ(shape.at("decoder.fc_out.weight"), (Shape{128, 256, 1}));
  EXPECT_EQ(shape.count("encoder.features.layer5.0.conv1.weight"), 0u);
}

static bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

TEST(ModelParameters, ZeroInitialisedLayersFollowSpec) {
  int zero_fc1 = 0;
  for (const auto& s : model_parameters(ModelConfig{})) {
    if (ends_with(s.name, "fc_1.weight")) {
      EXPECT_EQ(s.init, ParamInit::Zeros) << s.name;
      ++zero_fc1;
    }
    if (ends_with(s.name, "conv_gamma.weight") || ends_with(s.name, "conv_beta.weight") ||
        ends_with(s.name, "conv_beta.bias")) {
      EXPECT_EQ(s.init, ParamInit::Zeros) << s.name;
    }
    if (ends_with(s.name, "conv_gamma.bias") || ends_with(s.name, "running_var")) {
      EXPECT_EQ(s.init, ParamInit::Ones) << s.name;
    }
  }
  EXPECT_EQ(zero_fc1, 3 + 5);  // three mixer blocks, five decoder blocks
}

TEST(ModelConfig, JsonRoundTripAndValidation) {
  ModelConfig tiny = ModelConfig::tiny();
  nlohmann::json j = tiny;
  ModelConfig back = j.get<ModelConfig>();
  EXPECT_EQ(nlohmann::json(back), j);
  EXPECT_LT(count_trainable(model_parameters(tiny)), 100000);

  EXPECT_THROW(nlohmann::json({{"samples", 0}}).get<ModelConfig>(), Error);
  EXPECT_THROW(nlohmann::json({{"depth_min", 3.0}}).get<ModelConfig>(), Error);
  EXPECT_THROW(nlohmann::json({{"hiden_dim", 64}}).get<ModelConfig>(), Error);  // typo is named
  EXPECT_THROW(nlohmann::json({{"samples", "many"}}).get<ModelConfig>(), Error);
  EXPECT_EQ(nlohmann::json({{"samples", 64}}).get<ModelConfig>().samples, 64);
}

}  // namespace rayonet

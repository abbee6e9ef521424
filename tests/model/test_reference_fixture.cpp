// The PyTorch reference's fixture (tests/reference/make_fixtures.py) is read by our safetensors
// reader, and its state_dict has exactly the names and shapes of our parameter table.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>

#include "core/io/safetensors.hpp"
#include "core/model/parameters.hpp"
#include "tests/model/parity_fixture.hpp"

namespace rayonet {

TEST(ReferenceFixture, StateDictMatchesOurParameterTable) {
  const TensorFile& file = testing::parity_fixture();
  const ModelConfig config = nlohmann::json::parse(file.metadata.at("config")).get<ModelConfig>();
  EXPECT_EQ(nlohmann::json(config), nlohmann::json(ModelConfig::tiny()));

  std::set<std::string> reference;
  for (const auto& t : file.tensors)
    if (t.name.rfind("param.", 0) == 0) reference.insert(t.name.substr(6));
  std::set<std::string> ours;
  for (const auto& spec : model_parameters(config)) {
    ours.insert(spec.name);
    const HostTensor* t = file.find("param." + spec.name);
    ASSERT_NE(t, nullptr) << spec.name << " missing from the reference";
    EXPECT_EQ(t->shape, spec.shape) << spec.name;
    EXPECT_EQ(t->dtype, spec.kind == ParamKind::NumBatchesTracked ? DType::I64 : DType::F32) << spec.name;
    if (spec.trainable()) {
      EXPECT_NE(file.find("grad." + spec.name), nullptr) << spec.name;
    }
  }
  EXPECT_EQ(ours, reference);
}

}  // namespace rayonet

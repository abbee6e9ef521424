#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/model/checkpoint.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rayonet-ckpt-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // A tiny model with random weights, moved running statistics and optimiser state.
  void make(Context& ctx, ModelWeights& w, OptimizerState& opt) {
    w.initialize(ctx, 11);
    ctx.write(w.flat_params().buffer(), testing::random_vector(static_cast<std::size_t>(w.trainable_count()), 3).data());
    const Tensor& rm = w.tensor("decoder.bn.bn.running_mean");
    ctx.write(rm.buffer(), testing::random_vector(static_cast<std::size_t>(rm.numel()), 4).data());
    w.num_batches_tracked("decoder.bn.bn") = 17;
    opt = OptimizerState::zeros(ctx, w);
    ctx.write(opt.m.buffer(), testing::random_vector(static_cast<std::size_t>(opt.m.numel()), 5).data());
    ctx.write(opt.v.buffer(), testing::random_vector(static_cast<std::size_t>(opt.v.numel()), 6, 0.0f, 1.0f).data());
    opt.step = 123;
  }

  fs::path dir_;
};

TEST_F(CheckpointTest, RoundTripIsBitwiseWithOptimizerAndMetadata) {
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig::tiny());
  OptimizerState opt;
  make(ctx, w, opt);
  CheckpointSaveOptions options;
  options.optimizer = &opt;
  options.training_step = 123;
  options.metadata["rng"] = "state-42";
  save_checkpoint(ctx, path("a.safetensors"), w, options);

  ModelWeights back(ctx, ModelConfig::tiny());
  OptimizerState opt_back;
  const CheckpointContents c = load_checkpoint(ctx, path("a.safetensors"), back, &opt_back);
  EXPECT_EQ(c.training_step, 123);
  EXPECT_TRUE(c.has_optimizer);
  EXPECT_EQ(c.metadata.at("rng"), "state-42");
  EXPECT_FALSE(c.metadata.at("rayonet_version").empty());
  EXPECT_EQ(back.flat_params().to_host(ctx), w.flat_params().to_host(ctx));
  EXPECT_EQ(back.tensor("decoder.bn.bn.running_mean").to_host(ctx), w.tensor("decoder.bn.bn.running_mean").to_host(ctx));
  EXPECT_EQ(back.num_batches_tracked("decoder.bn.bn"), 17);
  EXPECT_EQ(opt_back.m.to_host(ctx), opt.m.to_host(ctx));
  EXPECT_EQ(opt_back.v.to_host(ctx), opt.v.to_host(ctx));
  EXPECT_EQ(opt_back.step, 123);
  EXPECT_EQ(nlohmann::json(checkpoint_config(path("a.safetensors"))), nlohmann::json(ModelConfig::tiny()));

  // Saving what was loaded gives the same bytes.
  CheckpointSaveOptions again = options;
  again.optimizer = &opt_back;
  save_checkpoint(ctx, path("b.safetensors"), back, again);
  std::ifstream a(path("a.safetensors"), std::ios::binary), b(path("b.safetensors"), std::ios::binary);
  EXPECT_TRUE(std::equal(std::istreambuf_iterator<char>(a), {}, std::istreambuf_iterator<char>(b)));
}

TEST_F(CheckpointTest, Fp16WeightsAreHalfTheSizeAndCloseButHaveNoOptimizer) {
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig::tiny());
  OptimizerState opt;
  make(ctx, w, opt);
  save_checkpoint(ctx, path("f32.safetensors"), w);
  CheckpointSaveOptions half;
  half.float_dtype = DType::F16;
  save_checkpoint(ctx, path("f16.safetensors"), w, half);
  EXPECT_LT(fs::file_size(path("f16.safetensors")), 0.6 * fs::file_size(path("f32.safetensors")));
  ModelWeights back(ctx, ModelConfig::tiny());
  const CheckpointContents c = load_checkpoint(ctx, path("f16.safetensors"), back);
  EXPECT_FALSE(c.has_optimizer);
  // fp16 keeps 11 significant bits: relative error below 2^-11.
  EXPECT_TRUE(testing::all_close(back.flat_params().to_host(ctx), w.flat_params().to_host(ctx), 1e-7, 1.0 / 2048));
  OptimizerState none;
  EXPECT_THROW(load_checkpoint(ctx, path("f16.safetensors"), back, &none), Error);
}

TEST_F(CheckpointTest, DamagedOrMismatchedCheckpointsAreNamedErrors) {
  Context& ctx = testing::device();
  ModelWeights w(ctx, ModelConfig::tiny());
  OptimizerState opt;
  make(ctx, w, opt);
  CheckpointSaveOptions options;
  options.optimizer = &opt;
  save_checkpoint(ctx, path("good.safetensors"), w, options);
  const auto size = fs::file_size(path("good.safetensors"));
  std::ifstream in(path("good.safetensors"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  std::uint64_t header_len = 0;
  std::memcpy(&header_len, bytes.data(), 8);
  const std::string header = bytes.substr(8, header_len);

  const auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream(path(name), std::ios::binary) << content;
  };
  // Truncated in the data area, and inside the header.
  write("truncated", bytes.substr(0, size - 1000));
  write("truncated_header", bytes.substr(0, 8 + header_len / 2));
  // A header that lies: one tensor's end offset moved past the data.
  std::string lying = header;
  const std::string key = "\"decoder.fc_out.bias\"";
  const auto at = lying.find(key);
  const auto offsets = lying.find("data_offsets\":[", at) + 15;
  const auto comma = lying.find(',', offsets), close = lying.find(']', comma);
  lying.replace(comma + 1, close - comma - 1, std::to_string(size * 2));
  std::string lying_file = bytes.substr(0, 8);
  const std::uint64_t new_len = lying.size();
  std::memcpy(lying_file.data(), &new_len, 8);
  write("lying", lying_file + lying + bytes.substr(8 + header_len));

  for (const char* name : {"truncated", "truncated_header", "lying"}) {
    ModelWeights target(ctx, ModelConfig::tiny());
    EXPECT_THROW(load_checkpoint(ctx, path(name), target), Error) << name;
  }
  try {
    ModelWeights target(ctx, ModelConfig::tiny());
    load_checkpoint(ctx, path("lying"), target);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("decoder.fc_out.bias"), std::string::npos) << e.what();
  }

  // A wrong shape and a missing tensor, written by our own writer so only that is wrong.
  TensorFile file = load_safetensors(path("good.safetensors"));
  for (auto& t : file.tensors)
    if (t.name == "decoder.block1.fc_0.weight") t.shape = {t.shape[0], t.shape[1]};
  save_safetensors(path("wrong_shape"), file);
  file = load_safetensors(path("good.safetensors"));
  file.tensors.erase(std::remove_if(file.tensors.begin(), file.tensors.end(),
                                    [](const HostTensor& t) { return t.name == "encoder.conv_local.bias"; }),
                     file.tensors.end());
  save_safetensors(path("missing"), file);
  for (const auto& [name, fragment] : std::vector<std::pair<std::string, std::string>>{
           {"wrong_shape", "decoder.block1.fc_0.weight"}, {"missing", "encoder.conv_local.bias"}}) {
    ModelWeights target(ctx, ModelConfig::tiny());
    try {
      load_checkpoint(ctx, path(name), target);
      ADD_FAILURE() << name << " loaded";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << "the file is named: " << e.what();
    }
  }
  // Another configuration.
  ModelWeights full(ctx, ModelConfig{});
  EXPECT_THROW(load_checkpoint(ctx, path("good.safetensors"), full), Error);
}

}  // namespace rayonet

// The bundled model's lookup: $RAYONET_MODEL first, then the searched folders in order, and
// an error that lists them when none holds the model.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "core/api/default_model.hpp"
#include "rayonet/rayonet.hpp"

namespace rayonet {

namespace fs = std::filesystem;

class DefaultModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const char* env = std::getenv("RAYONET_MODEL")) saved_ = env;
    ::unsetenv("RAYONET_MODEL");
    dir_ = fs::temp_directory_path() / ("rayonet-default-model-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (saved_.empty()) ::unsetenv("RAYONET_MODEL");
    else ::setenv("RAYONET_MODEL", saved_.c_str(), 1);
    fs::remove_all(dir_);
  }

  const fs::path source_model_ = fs::path(RAYONET_SOURCE_DIR) / "models" / kDefaultModelFile;
  fs::path dir_;
  std::string saved_;
};

TEST_F(DefaultModelTest, FindsTheSourceTreeModel) {
  EXPECT_EQ(default_model_dirs().back(), source_model_.parent_path().string());
  const std::string found = default_model_path();
  EXPECT_EQ(fs::path(found).filename(), kDefaultModelFile);
  EXPECT_EQ(fs::file_size(found), fs::file_size(source_model_));
  const std::string in_second = find_default_model({(dir_ / "empty").string(), source_model_.parent_path().string()});
  EXPECT_TRUE(fs::equivalent(in_second, source_model_));
}

TEST_F(DefaultModelTest, TheFirstFolderHoldingItWins) {
  std::ofstream(dir_ / kDefaultModelFile) << "x";
  EXPECT_EQ(default_model_path({dir_.string()}), (dir_ / kDefaultModelFile).string());
}

TEST_F(DefaultModelTest, TheEnvironmentVariableWins) {
  const fs::path other = dir_ / "other.safetensors";
  std::ofstream(other) << "x";
  std::ofstream(dir_ / kDefaultModelFile) << "x";
  ::setenv("RAYONET_MODEL", other.c_str(), 1);
  EXPECT_EQ(default_model_path({dir_.string()}), other.string());
  ::setenv("RAYONET_MODEL", (dir_ / "missing.safetensors").c_str(), 1);
  try {
    default_model_path();
    FAIL() << "a missing $RAYONET_MODEL was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("RAYONET_MODEL names '" + (dir_ / "missing.safetensors").string() + "'"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(DefaultModelTest, NoModelAnywhereListsThePlacesLookedAt) {
  const std::vector<std::string> dirs = {(dir_ / "a").string(), (dir_ / "b").string()};
  try {
    find_default_model(dirs);
    FAIL() << "no error without a model";
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("rayonet-demo.safetensors was not found"), std::string::npos) << message;
    for (const std::string& d : dirs)
      EXPECT_NE(message.find("\n  " + (fs::path(d) / kDefaultModelFile).string()), std::string::npos) << message;
  }
}

}  // namespace rayonet

// A small prepared dataset on disk for tests of the loader, the scheduler and training: real
// synth meshes through the real prepare, in a folder of its own that is removed afterwards.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/data/prepare.hpp"
#include "core/data/synth.hpp"

namespace rayonet::testing {

class TinyDataset {
 public:
  // `categories` first demo synth categories, `per_category` objects each; prepare with few views,
  // rays and evaluation points so it takes well under a second. The renders are synth's flat
  // grey-blue (its appearance files are removed before prepare): the training checks that use
  // this were sized for those, and coloured renders under random light learn more slowly.
  TinyDataset(int categories, int per_category, int views = 3, int rays = 300) {
    const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    root_ = std::filesystem::temp_directory_path() / ("rayonet-ds-" + std::to_string(::getpid()) + "-" + test);
    std::filesystem::remove_all(root_);
    data::SynthOptions synth;
    synth.per_category = per_category;
    synth.seed = 3;
    const auto& all = data::synth_demo_categories();
    synth.categories.assign(all.begin(), all.begin() + categories);
    for (const std::string& mesh : data::write_synth_dataset((root_ / "meshes").string(), synth))
      EXPECT_TRUE(std::filesystem::remove(data::appearance_path(mesh))) << mesh;
    data::PrepareOptions prepare;
    prepare.views = views;
    prepare.rays = rays;
    prepare.eval_points = 200;
    prepare.seed = 4;
    prepare.threads = 2;
    data::prepare_dataset((root_ / "meshes").string(), dir(), prepare);
  }
  ~TinyDataset() { std::filesystem::remove_all(root_); }
  TinyDataset(const TinyDataset&) = delete;
  TinyDataset& operator=(const TinyDataset&) = delete;

  std::string dir() const { return (root_ / "data").string(); }
  std::filesystem::path root() const { return root_; }

 private:
  std::filesystem::path root_;
};

}  // namespace rayonet::testing

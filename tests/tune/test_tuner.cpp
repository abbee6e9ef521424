// The tuner on the real device with test families whose cost and result depend on the
// profile: the fastest candidate that agrees is chosen and reaches a fresh Context through the
// tuning file; a wrong, invalid or unknown candidate is rejected and never chosen.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>

#include "core/ops/pointwise.hpp"
#include "core/tune/tuner.hpp"
#include "runtime/tuning_file.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

// A ReLU whose work and result follow pointwise_local: 64 runs it four times, 32 once but
// scales the result by 2 (a fast, wrong candidate), every other value (the default 256) 20 times.
tune::Family relu_family(Context& ctx) {
  // Large enough that a run takes milliseconds, well above the scheduling noise of a loaded machine.
  auto x = std::make_shared<Tensor>(Tensor::from_host(ctx, {1 << 20}, testing::random_vector(1 << 20, 1)));
  auto y = std::make_shared<Tensor>(Tensor::zeros(ctx, {1 << 20}));
  tune::Family f;
  f.name = "relu";
  f.cases = {{"relu 1048576",
              [&ctx, x, y] {
                const int local = ctx.profile().pointwise_local;
                const int runs = local == 64 ? 4 : local == 32 ? 1 : 20;
                for (int i = 0; i < runs; ++i) relu_forward(ctx, *x, *y);
                if (local == 32) scale_forward(ctx, *y, 2.0f, *y);
              },
              [&ctx, y] { return y->to_host(ctx); }}};
  f.candidates = {{"local 64", {{"pointwise_local", 64}}},
                  {"local 32 (wrong)", {{"pointwise_local", 32}}},
                  {"local too large", {{"pointwise_local", 1 << 30}}},
                  {"unknown parameter", {{"pointwise_locale", 64}}},
                  {"the default again", {{"pointwise_local", 256}}}};
  return f;
}

}  // namespace

TEST(Tuner, ChoosesTheFastestAgreeingCandidateAndAFreshContextLoadsIt) {
  const std::string programs = (fs::path(cache_dir()) / "programs").string();  // the suite's kernel cache
  const fs::path dir = fs::temp_directory_path() / ("rayonet_tuner_test_" + std::to_string(getpid()));
  fs::remove_all(dir);
  testing::ScopedVariable cache("RAYONET_CACHE_DIR", dir.string());
  testing::ScopedVariable unforced("RAYONET_DEVICE_PROFILE", std::nullopt);
  const DeviceInfo device = testing::device().device();

  Context ctx(device, ContextOptions{programs});
  ASSERT_EQ(ctx.profile().pointwise_local, 256);
  tune::TuneOptions options;
  options.repeats = 3;
  const tune::TuneResult result = tune::tune(ctx, {relu_family(ctx)}, options);
  ASSERT_EQ(result.families.size(), 1u);
  const tune::FamilyResult& f = result.families[0];
  ASSERT_EQ(f.candidates.size(), 5u) << "the default's twin is not run again";
  EXPECT_EQ(f.candidates[0].candidate.name, "default");
  EXPECT_TRUE(f.candidates[1].accepted) << f.candidates[1].rejection;
  EXPECT_EQ(f.candidates[f.winner].candidate.name, "local 64");
  EXPECT_LT(f.candidates[1].ms, f.candidates[0].ms);
  EXPECT_FALSE(f.candidates[2].accepted);
  EXPECT_NE(f.candidates[2].rejection.find("relu 1048576: output"), std::string::npos) << f.candidates[2].rejection;
  EXPECT_FALSE(f.candidates[3].accepted);
  EXPECT_NE(f.candidates[3].rejection.find("pointwise_local"), std::string::npos) << f.candidates[3].rejection;
  EXPECT_FALSE(f.candidates[4].accepted);
  EXPECT_NE(f.candidates[4].rejection.find("unknown parameter 'pointwise_locale'"), std::string::npos)
      << f.candidates[4].rejection;
  EXPECT_EQ(result.profile.pointwise_local, 64);
  EXPECT_EQ(ctx.profile().pointwise_local, 64);

  const nlohmann::json results = tune::results_json(result);
  EXPECT_EQ(results["relu"]["winner"], "local 64");
  EXPECT_TRUE(results["relu"]["candidates"][2].contains("rejected"));
  const std::string path = write_tuning_file(device, result.profile, results);
  Context fresh(device, ContextOptions{programs});
  EXPECT_EQ(fresh.profile().pointwise_local, 64);
  EXPECT_EQ(fresh.profile().origin, "tuning file " + path);
  fs::remove_all(dir);
}

TEST(Tuner, KeepsTheDefaultWhenNoCandidateIsClearlyFaster) {
  Context ctx(testing::device().device(), ContextOptions{});
  const DeviceProfile before = ctx.profile();
  tune::Family f = relu_family(ctx);
  f.candidates = {{"local 64", {{"pointwise_local", 64}}}};  // a fifth of the default's work
  tune::TuneOptions options;
  options.min_gain = 0.99;  // asks for a hundred times faster
  const tune::TuneResult result = tune::tune(ctx, {f}, options);
  ASSERT_TRUE(result.families[0].candidates[1].accepted) << result.families[0].candidates[1].rejection;
  EXPECT_EQ(result.families[0].winner, 0u);
  EXPECT_EQ(ctx.profile().parameters(), before.parameters());
}

}  // namespace rayonet

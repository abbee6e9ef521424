// Training end to end on a real prepared dataset with a small network: exact resume, refusal
// to overwrite a run, non-finite detection that leaves the checkpoint alone, configs, and that
// a short run learns more than a constant prediction scores.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include "core/data/scheduler.hpp"
#include "core/io/safetensors.hpp"
#include "core/model/checkpoint.hpp"
#include "core/train/metrics_log.hpp"
#include "core/train/trainer.hpp"
#include "tests/data/dataset_fixture.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

TrainConfig small_config() {
  TrainConfig c;
  c.model = ModelConfig::tiny();
  c.model.samples = 128;  // the dataset's
  c.train.batch_images = 4;
  c.train.rays_per_image = 64;
  c.train.lr = 1e-3;
  c.train.steps = 6;
  c.train.val_every = 3;
  c.train.val_rays_per_image = 64;
  c.train.val_batch_images = 4;
  c.train.checkpoint_every = 3;
  c.train.log_every = 1;
  c.train.seed = 11;
  return c;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every tensor of two checkpoints (weights, BN statistics, Adam state), bitwise.
void expect_identical_checkpoints(const fs::path& a, const fs::path& b) {
  const TensorFile fa = load_safetensors(a.string()), fb = load_safetensors(b.string());
  ASSERT_EQ(fa.tensors.size(), fb.tensors.size());
  for (const HostTensor& t : fa.tensors) {
    const HostTensor* u = fb.find(t.name);
    ASSERT_NE(u, nullptr) << t.name;
    EXPECT_EQ(t.values, u->values) << t.name;
    EXPECT_EQ(t.ints, u->ints) << t.name;
  }
  EXPECT_EQ(fa.metadata.at("training_step"), fb.metadata.at("training_step"));
}

}  // namespace

class TrainerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    runs_ = fs::path(dataset_.root()) / "runs";
    fs::create_directories(runs_);
  }
  testing::TinyDataset dataset_{2, 5, 3, 200};
  fs::path runs_;
};

TEST_F(TrainerTest, HalfThenResumeIsBitwiseTheStraightRun) {
  Context& ctx = testing::device();
  TrainConfig c = small_config();
  {
    TrainingRun straight(ctx, c, dataset_.dir(), (runs_ / "straight").string());
    const TrainSummary s = straight.run();
    EXPECT_EQ(s.last_step, 6);
    EXPECT_FALSE(s.stopped);
  }
  c.train.steps = 3;
  {
    TrainingRun first_half(ctx, c, dataset_.dir(), (runs_ / "resumed").string());
    EXPECT_EQ(first_half.run().last_step, 3);
  }
  c.train.steps = 6;
  TrainStart resume;
  resume.resume = true;
  TrainingRun second_half(ctx, c, dataset_.dir(), (runs_ / "resumed").string(), resume);
  EXPECT_EQ(second_half.step(), 3);
  EXPECT_EQ(second_half.run().last_step, 6);
  expect_identical_checkpoints(runs_ / "straight" / "last.safetensors", runs_ / "resumed" / "last.safetensors");

  // The log of the resumed run has each step once.
  const auto records = MetricsLog((runs_ / "resumed" / "log.jsonl").string()).read();
  std::vector<std::int64_t> train_steps;
  for (const auto& r : records)
    if (r.contains("loss")) train_steps.push_back(r["step"].get<std::int64_t>());
  EXPECT_EQ(train_steps, (std::vector<std::int64_t>{1, 2, 3, 4, 5, 6}));
  for (const char* f : {"config.json", "best.safetensors", "curves.png", "log.jsonl"})
    EXPECT_TRUE(fs::exists(runs_ / "resumed" / f)) << f;
}

TEST_F(TrainerTest, StopFlagWritesTheStepReachedAndResumeContinues) {
  Context& ctx = testing::device();
  TrainConfig c = small_config();
  c.train.checkpoint_every = 100;
  c.train.val_every = 100;
  std::atomic<bool> stop{false};
  {
    TrainingRun t(ctx, c, dataset_.dir(), (runs_ / "a").string());
    const TrainSummary s = t.run([&](const StepReport& r) { stop = r.step == 2; }, &stop);
    EXPECT_TRUE(s.stopped);
    EXPECT_EQ(s.last_step, 2);
  }
  TrainStart resume;
  resume.resume = true;
  TrainingRun t(ctx, c, dataset_.dir(), (runs_ / "a").string(), resume);
  EXPECT_EQ(t.step(), 2);
}

// An object whose prepare did not finish (no `done` marker) is left out and reported, and the
// run goes on with the others.
TEST_F(TrainerTest, AnObjectWithoutItsDoneMarkerIsSkippedAndReported) {
  Context& ctx = testing::device();
  TrainConfig c = small_config();
  c.train.steps = 2;
  const data::DatasetObject unfinished = data::list_split(dataset_.dir(), "train").front();
  fs::remove(fs::path(unfinished.dir) / "done");
  TrainingRun run(ctx, c, dataset_.dir(), (runs_ / "skip").string());
  ASSERT_EQ(run.incomplete_objects().size(), 1u);
  EXPECT_EQ(run.incomplete_objects()[0].dir, unfinished.dir);
  EXPECT_EQ(run.run().last_step, 2);
}

TEST_F(TrainerTest, ANewRunRefusesAFolderWithACheckpoint) {
  Context& ctx = testing::device();
  TrainConfig c = small_config();
  c.train.steps = 1;
  { TrainingRun(ctx, c, dataset_.dir(), (runs_ / "r").string()).run(); }
  EXPECT_THROW(TrainingRun(ctx, c, dataset_.dir(), (runs_ / "r").string()), Error);
  // Resuming with another architecture is refused too.
  TrainConfig other = c;
  other.model.hidden_dim = 8;
  TrainStart resume;
  resume.resume = true;
  EXPECT_THROW(TrainingRun(ctx, other, dataset_.dir(), (runs_ / "r").string(), resume), Error);
  EXPECT_THROW(TrainingRun(ctx, c, dataset_.dir(), (runs_ / "nothing-here").string(), resume), Error);
}

TEST_F(TrainerTest, NonFiniteLossStopsAndLeavesTheCheckpointUntouched) {
  Context& ctx = testing::device();
  TrainConfig c = small_config();
  c.train.steps = 2;
  c.train.checkpoint_every = 1;
  { TrainingRun(ctx, c, dataset_.dir(), (runs_ / "nf").string()).run(); }
  const fs::path last = runs_ / "nf" / "last.safetensors";
  // An absurd learning rate sends the weights to ~1e30 in one step; the next forward overflows.
  c.train.lr = 1e30;
  c.train.steps = 10;
  TrainStart resume;
  resume.resume = true;
  TrainingRun t(ctx, c, dataset_.dir(), (runs_ / "nf").string(), resume);
  std::string before;
  try {
    t.run([&](const StepReport&) { before = read_bytes(last); });
    ADD_FAILURE() << "no error from a diverging run";
  } catch (const NonFiniteError& e) {
    std::cout << e.what() << "\n";
    EXPECT_NE(std::string(e.what()).find("not applied"), std::string::npos);
  }
  ASSERT_FALSE(before.empty());
  EXPECT_EQ(read_bytes(last), before) << "the last good checkpoint changed";
  ModelWeights w(ctx, c.model);
  EXPECT_NO_THROW(load_checkpoint(ctx, last.string(), w));
}

TEST_F(TrainerTest, ModelAndDatasetSampleCountsMustAgree) {
  Context& ctx = testing::device();
  TrainConfig c = small_config();
  c.model.samples = 8;
  try {
    TrainingRun t(ctx, c, dataset_.dir(), (runs_ / "s").string());
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("samples"), std::string::npos) << e.what();
  }
}

TEST(TrainConfig, JsonRoundTripOverridesAndTypos) {
  TrainConfig c = small_config();
  apply_override(c, "train.lr=0.003");
  apply_override(c, "model.widths=[8,8,16,32]");
  apply_override(c, "train.jitter_hue=0.05");
  EXPECT_DOUBLE_EQ(c.train.lr, 0.003);
  EXPECT_EQ(c.model.widths[3], 32);
  EXPECT_FLOAT_EQ(c.train.color_jitter.hue, 0.05f);
  const TrainConfig back = train_config_from_json_text(to_json_text(c), "test");
  EXPECT_EQ(to_json_text(back), to_json_text(c));
  EXPECT_THROW(apply_override(c, "train.learning_rate=1"), Error);
  EXPECT_THROW(apply_override(c, "train.lr=-1"), Error);
  EXPECT_THROW(apply_override(c, "train.jitter_brightness=2"), Error);
  EXPECT_THROW(apply_override(c, "lr=1"), Error);
  EXPECT_THROW(train_config_from_json_text("{\"train\": {\"stpes\": 3}}", "typo"), Error);
  EXPECT_THROW(train_config_from_json_text("{\"train\": ", "broken"), Error);
}

// Numbers a config file gives are checked against their types and caps: nlohmann's own
// conversion of 1e300 to an int is undefined behaviour, and 2^31 - 1 channels overflowed the
// mixer's input width.
TEST(TrainConfig, NumbersOutsideTheirRangesAreRefused) {
  const auto expect_refused = [](const std::string& text, const std::string& why) {
    try {
      train_config_from_json_text(text, "hostile.json");
      ADD_FAILURE() << "no error for " << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("hostile.json"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  expect_refused(R"({"train": {"batch_images": 1e300}})", "'batch_images' must be an integer");
  expect_refused(R"({"train": {"steps": 18446744073709551615}})", "'steps' must be an integer");
  expect_refused(R"({"train": {"seed": -1}})", "'seed' must be an integer in [0, 18446744073709551615]");
  expect_refused(R"({"model": {"widths": [8, 8, 16, 1.5e10]}})", "'widths' must be an integer");
  expect_refused(R"({"model": {"local_dim": 2147483647}})", "local_dim and hidden_dim must lie in [1, 65536]");
}

// One run of the CI training check below from `seed` (weight initialisation and data stream):
// the val ray IoU after its 300 steps, and the IoU of the all-full prediction on the same rays.
struct TinyRunIou {
  double trained = 0, all_full = 0;
};

TinyRunIou train_tiny_network(Context& ctx, const testing::TinyDataset& ds, std::uint64_t seed) {
  TrainConfig c;
  c.model = ModelConfig::tiny();
  c.model.samples = 128;
  c.train.batch_images = 8;
  c.train.rays_per_image = 256;
  c.train.lr = 1e-3;
  c.train.steps = 300;
  c.train.val_every = 300;
  c.train.val_rays_per_image = 512;
  c.train.val_batch_images = 8;
  c.train.checkpoint_every = 300;
  c.train.log_every = 50;
  c.train.seed = seed;
  TrainingRun t(ctx, c, ds.dir(), (ds.root() / ("run" + std::to_string(seed))).string());
  const TrainSummary s = t.run();

  data::SchedulerOptions o;
  o.batch_images = 8;
  o.rays_per_image = 512;
  o.image_size = c.model.image_size;
  o.seed = c.train.seed;
  o.train = false;
  data::BatchScheduler val(data::list_split(ds.dir(), "val"), o);
  double full_iou = 0;
  int images = 0;
  while (auto b = val.next()) {
    const std::size_t per_image = static_cast<std::size_t>(b->rays) * b->samples;
    for (int i = 0; i < b->images; ++i) {
      double occupied = 0;
      for (std::size_t k = 0; k < per_image; ++k) occupied += b->occupancy[i * per_image + k];
      full_iou += occupied / static_cast<double>(per_image);
      ++images;
    }
  }
  std::cout << "seed " << seed << ": val ray IoU after " << s.last_step << " steps: " << s.last_val_iou
            << " (all-empty 0, all-full " << full_iou / images << ")\n";
  return {s.last_val_iou, full_iou / images};
}

// The CI training check: a reduced network on a small synthetic set, a few minutes at
// most, must beat both constant predictions on the val rays: all-empty scores IoU 0, all-full
// scores the occupied share of the samples (0.024-0.031).
// One run's IoU after 300 steps is chaotic in the rounding of its sums: with the conv weight
// gradient summed in blocks of 256 pixels, seeds 0-7 gave 0.061-0.146; summed per image, as
// it was, 0.084-0.256 (seed 0 0.256, the others at most 0.150), and with a learning rate 1e-6
// larger 0.083-0.187 (seed 0 0.187, seed 4 0.089 instead of 0.141). So the check averages
// three seeds and asks for a margin below the lowest mean of three seeds seen (0.090), above
// the mean of these seeds with the conv weight gradients' sign flipped (0.047). It does not
// catch a zero conv weight gradient (0.080-0.164): the decoder learns from a frozen encoder.
TEST(TrainingLearns, TinyNetworkBeatsConstantPredictions) {
  testing::TinyDataset ds(4, 6, 4, 600);
  Context& ctx = testing::device();
  constexpr std::uint64_t kSeeds[] = {1, 2, 3};
  TinyRunIou mean;
  for (const std::uint64_t seed : kSeeds) {
    const TinyRunIou run = train_tiny_network(ctx, ds, seed);
    mean.trained += run.trained / std::size(kSeeds);
    mean.all_full += run.all_full / std::size(kSeeds);
  }
  std::cout << "mean val ray IoU " << mean.trained << " (all-full " << mean.all_full << ")\n";
  ::testing::Test::RecordProperty("val_iou", std::to_string(mean.trained));
  ::testing::Test::RecordProperty("all_full_iou", std::to_string(mean.all_full));
  EXPECT_GT(mean.trained, 2 * mean.all_full);
  EXPECT_GT(mean.trained, 0.07);
}

}  // namespace rayonet

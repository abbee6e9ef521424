// The public Trainer: trains a small network on a real prepared dataset through the public
// header only, resumes, and its best checkpoint feeds a Reconstructor.
#include <atomic>
#include <filesystem>

#include "rayonet/rayonet.hpp"
#include "tests/data/dataset_fixture.hpp"

namespace {

const std::vector<std::string> kTiny = {
    "model.image_size=64",   "model.widths=[8,8,16,16]", "model.global_dim=16",  "model.local_dim=16",
    "model.hidden_dim=16",   "model.mixer_blocks=2",     "model.decoder_blocks=2", "train.batch_images=2",
    "train.rays_per_image=32", "train.val_every=2",      "train.val_rays_per_image=32", "train.checkpoint_every=2",
    "train.steps=2"};

TEST(TrainerApi, TrainsResumesAndFeedsAReconstructor) {
  rayonet::testing::TinyDataset ds(2, 5, 2, 100);
  const std::string run = (ds.root() / "run").string();
  int reports = 0;
  double best = 0;
  {
    rayonet::Trainer trainer(ds.dir(), run, "", kTiny);
    EXPECT_EQ(trainer.step(), 0);
    best = trainer.train([&](const rayonet::TrainProgress& p) {
      ++reports;
      EXPECT_EQ(p.steps, 2);
      EXPECT_TRUE(std::isfinite(p.loss));
    });
    EXPECT_EQ(trainer.step(), 2);
  }
  EXPECT_EQ(reports, 2);
  EXPECT_GE(best, 0.0);
  EXPECT_LE(best, 1.0);

  rayonet::Trainer resumed(ds.dir(), run, "", {"train.steps=4"}, true);
  EXPECT_EQ(resumed.step(), 2);
  resumed.train();
  EXPECT_EQ(resumed.step(), 4);
  EXPECT_THROW(rayonet::Trainer(ds.dir(), run, "", kTiny), std::runtime_error);  // the folder holds a run

  rayonet::Reconstructor reconstructor(resumed.best_checkpoint());
  rayonet::ReconstructOptions o;
  o.resolution = 8;
  o.grid_size = 16;
  const std::vector<float> grey(3 * 40 * 30, 0.5f);
  const rayonet::ReconstructionResult r = reconstructor.reconstruct(grey, 40, 30, o);
  EXPECT_EQ(r.probabilities.size(), 8u * 8u * 128u);
}

// TrainerOptions reach the run (what `rayonet train` relies on), info() describes it, a stop
// flag ends train() before the next step, and result() says how it ended.
TEST(TrainerApi, OptionsInfoStopAndResult) {
  rayonet::testing::TinyDataset ds(2, 5, 2, 100);
  const std::string run = (ds.root() / "run").string();
  rayonet::TrainerOptions o;
  o.overrides = kTiny;
  o.init_encoder = (ds.root() / "no-such-encoder.safetensors").string();
  EXPECT_THROW(rayonet::Trainer(ds.dir(), run, o), std::runtime_error);  // the encoder init is read
  o.init_encoder.clear();
  rayonet::Trainer trainer(ds.dir(), run, o);
  const rayonet::TrainerInfo& info = trainer.info();
  EXPECT_EQ(info.rank, 0);
  EXPECT_EQ(info.ranks, 1);
  EXPECT_FALSE(info.device_name.empty());
  EXPECT_EQ(info.first_step, 0);
  EXPECT_EQ(info.steps, 2);
  EXPECT_EQ(info.batch_images, 2);
  EXPECT_EQ(info.rays_per_image, 32);

  std::atomic<bool> stop{true};
  trainer.train({}, &stop);
  EXPECT_TRUE(trainer.result().stopped);
  EXPECT_EQ(trainer.result().last_step, 0);
  EXPECT_EQ(trainer.result().times.steps, 0);
  stop = false;
  trainer.train({}, &stop);
  const rayonet::TrainResult& r = trainer.result();
  EXPECT_FALSE(r.stopped);
  EXPECT_EQ(r.last_step, 2);
  EXPECT_EQ(r.times.steps, 2);
  EXPECT_GT(r.times.forward, 0.0);
  EXPECT_GE(r.best_val_iou, 0.0);
  EXPECT_GT(r.best_step, 0);

  o.resume = true;
  o.overrides = {"train.steps=4"};
  o.init_encoder = "encoder.safetensors";
  EXPECT_THROW(rayonet::Trainer(ds.dir(), run, o), std::runtime_error);  // new runs only
}

}  // namespace

// Data-parallel training (core/train/distributed.hpp): the sharded batch stream, and, through
// the `rayonet` command under `mpirun -np 2` (skipped when rayonet was built without MPI or
// mpirun is missing), that two ranks with synchronised batch norm train the same weights as
// one process on the same global batch, that resume works across rank counts, and that a
// rank that dies or hangs ends the job in bounded time.
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include "core/data/scheduler.hpp"
#include "core/io/safetensors.hpp"
#include "core/train/distributed.hpp"
#include "core/train/metrics_log.hpp"
#include "core/train/train_config.hpp"
#include "runtime/error.hpp"
#include "tests/data/dataset_fixture.hpp"

#ifndef RAYONET_TOOL
#define RAYONET_TOOL ""
#endif
#ifndef RAYONET_MPIEXEC
#define RAYONET_MPIEXEC ""
#endif

namespace rayonet {

namespace fs = std::filesystem;

namespace {

TrainConfig mpi_config() {
  TrainConfig c;
  c.model = ModelConfig::tiny();
  c.model.samples = 128;  // the dataset's
  c.train.batch_images = 4;
  c.train.rays_per_image = 64;
  c.train.lr = 1e-3;
  c.train.steps = 4;
  c.train.val_every = 4;
  c.train.val_rays_per_image = 64;
  c.train.val_batch_images = 4;
  c.train.checkpoint_every = 2;
  c.train.log_every = 1;
  c.train.seed = 5;
  c.train.workers = 1;
  return c;
}

struct Result {
  int code = -1;
  double seconds = 0;
  std::string output;
};

// Runs a shell command, output and error together.
Result run(const std::string& command) {
  Result r;
  const auto t0 = std::chrono::steady_clock::now();
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) r.output += buf;
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

// The environment of every rank: one PoCL thread each (two ranks share this machine), and
// Open MPI's consent to run as root (CI runs as root).
const char* kEnv =
    "POCL_MAX_PTHREAD_COUNT=1 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
    "OMPI_MCA_rmaps_base_oversubscribe=1 ";

// `wrap` goes between the environment and mpirun (e.g. "timeout 120 ").
std::string mpirun(int ranks, const std::string& wrap = "") {
  // The ranks run on this machine, so they inherit the environment (no -x needed).
  return std::string(kEnv) + wrap + RAYONET_MPIEXEC + " -np " + std::to_string(ranks) + " --oversubscribe ";
}

// Relative L2 distance of the float tensors whose names start with `prefix` (all: "").
double relative_distance(const TensorFile& a, const TensorFile& b, const std::string& prefix) {
  double diff = 0, norm = 0;
  for (const HostTensor& t : a.tensors) {
    if (t.dtype != DType::F32 || t.name.rfind(prefix, 0) != 0) continue;
    const HostTensor* u = b.find(t.name);
    EXPECT_NE(u, nullptr) << t.name;
    if (!u) continue;
    EXPECT_EQ(t.values.size(), u->values.size()) << t.name;
    for (std::size_t i = 0; i < t.values.size() && i < u->values.size(); ++i) {
      const double d = static_cast<double>(t.values[i]) - u->values[i];
      diff += d * d;
      norm += static_cast<double>(t.values[i]) * t.values[i];
    }
  }
  return std::sqrt(diff / std::max(norm, 1e-30));
}

// Per-step training records of a run's log.
std::vector<nlohmann::json> steps_of(const fs::path& run) {
  std::vector<nlohmann::json> out;
  for (const nlohmann::json& r : MetricsLog((run / "log.jsonl").string()).read())
    if (r.contains("loss")) out.push_back(r);
  return out;
}

class DistributedTraining : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!built_with_mpi()) GTEST_SKIP() << "rayonet was built without MPI (RAYONET_MPI off or no MPI found)";
    if (std::string(RAYONET_MPIEXEC).empty() || !fs::exists(RAYONET_MPIEXEC)) GTEST_SKIP() << "no mpirun";
    runs_ = dataset_.root() / "runs";
    fs::create_directories(runs_);
    config_path_ = (runs_ / "config.json").string();
    std::ofstream(config_path_) << to_json_text(mpi_config());
  }
  std::string train(const fs::path& out, const std::string& extra = "") const {
    return std::string(RAYONET_TOOL) + " train --data " + dataset_.dir() + " --out " + out.string() + " " + extra;
  }
  testing::TinyDataset dataset_{2, 5, 3, 200};
  fs::path runs_;
  std::string config_path_;
};

}  // namespace

TEST(DistributedSchedule, ShardsOfABatchAreTheBatch) {
  testing::TinyDataset dataset(2, 5, 3, 200);
  const std::vector<data::DatasetObject> objects = data::list_split(dataset.dir(), "train");
  data::SchedulerOptions o;
  o.batch_images = 6;
  o.rays_per_image = 16;
  o.image_size = 32;
  o.seed = 9;
  o.workers = 1;
  const data::BatchScheduler whole(objects, o);
  for (int ranks : {2, 3}) {
    for (std::int64_t index : {0, 1, 5}) {
      const data::BatchPlan all = whole.plan(index);
      data::BatchPlan joined;
      for (int r = 0; r < ranks; ++r) {
        data::SchedulerOptions so = o;
        so.shard_images = o.batch_images / ranks;
        so.shard_begin = r * so.shard_images;
        const data::BatchPlan part = data::BatchScheduler(objects, so).plan(index);
        EXPECT_EQ(part.epoch, all.epoch);
        joined.object.insert(joined.object.end(), part.object.begin(), part.object.end());
        joined.view.insert(joined.view.end(), part.view.begin(), part.view.end());
        joined.rays.insert(joined.rays.end(), part.rays.begin(), part.rays.end());
      }
      EXPECT_EQ(joined.object, all.object) << ranks << " ranks, batch " << index;
      EXPECT_EQ(joined.view, all.view);
      EXPECT_EQ(joined.rays, all.rays);
    }
  }
  data::SchedulerOptions bad = o;
  bad.shard_images = 4;
  bad.shard_begin = 4;
  EXPECT_THROW({ data::BatchScheduler s(objects, bad); }, Error);
}

TEST(DistributedCommunicator, SingleProcessWithoutMpirun) {
  const std::shared_ptr<Communicator> c = single_process_communicator();
  EXPECT_EQ(c->rank(), 0);
  EXPECT_EQ(c->size(), 1);
  float v[2] = {1.5f, -2.0f};
  c->allreduce_sum(v, 2, "test");
  EXPECT_EQ(v[0], 1.5f);
  EXPECT_EQ(v[1], -2.0f);
}

// N = 2 with synchronised BN against N = 1 on the same global batch (4 images, 2 per rank),
// after 4 Adam steps: weights, BN running statistics and Adam moments agree to rounding, and
// so do the per-step loss and gradient norm. Per-rank BN, the control, differs visibly (so the
// comparison can fail). Then a run of 2 steps in one process resumed by 2 ranks to step 4.
TEST_F(DistributedTraining, TwoRanksWithSyncBatchNormMatchOneProcess) {
  const std::string cfg = "--config " + config_path_;
  const Result one = run(std::string(kEnv) + train(runs_ / "one", cfg));
  ASSERT_EQ(one.code, 0) << one.output;
  const Result two = run(mpirun(2) + train(runs_ / "two", cfg));
  ASSERT_EQ(two.code, 0) << two.output;
  const Result per_rank = run(mpirun(2) + train(runs_ / "per-rank", cfg + " --batchnorm rank"));
  ASSERT_EQ(per_rank.code, 0) << per_rank.output;
  const Result half = run(std::string(kEnv) + train(runs_ / "resumed", cfg + " --steps 2"));
  ASSERT_EQ(half.code, 0) << half.output;
  const Result resumed = run(mpirun(2) + train(runs_ / "resumed", "--resume --steps 4"));
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  std::printf("seconds: one process %.1f, two ranks %.1f, per-rank BN %.1f, 2 steps + resume on 2 ranks %.1f + %.1f\n",
              one.seconds, two.seconds, per_rank.seconds, half.seconds, resumed.seconds);

  const TensorFile a = load_safetensors((runs_ / "one" / "last.safetensors").string());
  const TensorFile b = load_safetensors((runs_ / "two" / "last.safetensors").string());
  const TensorFile p = load_safetensors((runs_ / "per-rank" / "last.safetensors").string());
  const TensorFile r = load_safetensors((runs_ / "resumed" / "last.safetensors").string());
  EXPECT_EQ(b.metadata.at("training_step"), "4");
  EXPECT_EQ(r.metadata.at("training_step"), "4");
  // Adam's m is linear in the gradients (a wrong averaging factor shows at once); the weights
  // include every step's update; running_mean / running_var are the BN batch statistics.
  // Tolerances: rounding (seen: 8e-4 over all tensors, 1e-4 for m and v, 2e-6 for the running
  // statistics; Adam turns rounding in near-zero gradients into lr-sized steps); per-rank BN
  // is 4e-2 .. 6e-1 away.
  const std::pair<const char*, double> checks[] = {
      {"", 5e-3}, {"optimizer.adam.m", 1e-3}, {"optimizer.adam.v", 1e-3}, {"encoder.features.bn1.running", 1e-4}};
  const double tol = 1e-3;
  for (const auto& [prefix, limit] : checks) {
    const double d = relative_distance(a, b, prefix), dr = relative_distance(a, r, prefix);
    std::printf("relative distance to one process, %-30s: two ranks %.3g, resumed on two ranks %.3g, per-rank BN %.3g\n",
                *prefix ? prefix : "(all tensors)", d, dr, relative_distance(a, p, prefix));
    EXPECT_LT(d, limit) << prefix;
    EXPECT_LT(dr, limit) << prefix;
  }
  // The control: per-rank statistics are another computation.
  EXPECT_GT(relative_distance(a, p, "optimizer.adam.m"), 10 * tol);

  const std::vector<nlohmann::json> la = steps_of(runs_ / "one"), lb = steps_of(runs_ / "two");
  ASSERT_EQ(la.size(), 4u);
  ASSERT_EQ(lb.size(), 4u);
  for (std::size_t i = 0; i < la.size(); ++i) {
    const double loss = la[i]["loss"], norm = la[i]["grad_norm"];
    EXPECT_NEAR(lb[i]["loss"].get<double>(), loss, 1e-4 * std::abs(loss)) << "step " << i + 1;
    EXPECT_NEAR(lb[i]["grad_norm"].get<double>(), norm, 1e-3 * norm) << "step " << i + 1;
  }
  // Rank 0 alone writes: one log line per step, not two.
  EXPECT_EQ(la.size(), lb.size());
}

// A rank killed at step 3 (SIGKILL, after the checkpoint of step 2): the job ends in bounded
// time with a non-zero exit and a message naming the dead rank, and resuming (here in one
// process: any N) continues from step 2.
TEST_F(DistributedTraining, KilledRankEndsTheJobAndResumeContinues) {
  const std::string cfg = "--config " + config_path_;
  const Result killed = run(mpirun(2, "RAYONET_TEST_DIE_AT_STEP=3 timeout 120 ") + train(runs_ / "run", cfg));
  std::printf("killed run: exit %d after %.1f s\n%s\n", killed.code, killed.seconds, killed.output.c_str());
  EXPECT_NE(killed.code, 0);
  EXPECT_NE(killed.code, 124) << "the job hung until timeout(1) ended it";
  EXPECT_NE(killed.output.find("killing itself at step 3"), std::string::npos);
  // Open MPI's mpirun names the rank that died and ends the others.
  EXPECT_NE(killed.output.find("signal 9"), std::string::npos) << killed.output;
  const TensorFile at2 = load_safetensors((runs_ / "run" / "last.safetensors").string());
  EXPECT_EQ(at2.metadata.at("training_step"), "2");
  // Resumed by one process (the two-rank run's checkpoint is an ordinary one).
  const Result resumed = run(std::string(kEnv) + train(runs_ / "run", "--resume"));
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_EQ(load_safetensors((runs_ / "run" / "last.safetensors").string()).metadata.at("training_step"), "4");
  const std::vector<nlohmann::json> log = steps_of(runs_ / "run");
  ASSERT_EQ(log.size(), 4u);  // steps 1, 2 from the killed run, 3, 4 from the resumed one
  for (std::size_t i = 0; i < log.size(); ++i) EXPECT_EQ(log[i]["step"].get<int>(), static_cast<int>(i + 1));
}

// A rank that hangs (alive, never reaching the next collective): the other rank's watchdog
// ends the job after --mpi-timeout with rayonet's message.
TEST_F(DistributedTraining, HungRankEndsTheJobAfterTheTimeout) {
  const std::string cfg = "--config " + config_path_ + " --mpi-timeout 5";
  const Result hung = run(mpirun(2, "RAYONET_TEST_HANG_AT_STEP=2 timeout 120 ") + train(runs_ / "run", cfg));
  std::printf("hung run: exit %d after %.1f s\n%s\n", hung.code, hung.seconds, hung.output.c_str());
  EXPECT_NE(hung.code, 0);
  EXPECT_NE(hung.code, 124) << "the job hung until timeout(1) ended it";
  EXPECT_NE(hung.output.find("has not finished after"), std::string::npos) << hung.output;
  EXPECT_LT(hung.seconds, 60);
}

}  // namespace rayonet

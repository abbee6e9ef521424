// Training survives faults, through the `rayonet` tool as a user runs it: SIGKILL at seeded
// random moments (steps, validation, checkpoint writes, start-up) and --resume each time end
// bitwise where an unbroken run ends, with every checkpoint on disk loadable after every kill;
// a checkpoint write that fails (past a file size limit, as on a full disk) stops the run with
// a message naming the file and leaves the previous checkpoint as it was; a corrupt
// last.safetensors is refused on --resume.
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/io/safetensors.hpp"
#include "core/model/checkpoint.hpp"
#include "core/train/metrics_log.hpp"
#include "core/train/train_config.hpp"
#include "tests/data/dataset_fixture.hpp"
#include "tests/testing.hpp"

#ifndef RAYONET_TOOL
#define RAYONET_TOOL ""
#endif

namespace rayonet {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

TrainConfig fault_config() {
  TrainConfig c;
  c.model = ModelConfig::tiny();
  c.model.samples = 128;  // the dataset's
  c.train.batch_images = 2;
  c.train.rays_per_image = 32;
  c.train.lr = 1e-3;
  c.train.steps = 24;
  c.train.val_every = 6;
  c.train.val_rays_per_image = 32;
  c.train.val_batch_images = 2;
  c.train.checkpoint_every = 2;
  c.train.log_every = 1;
  c.train.seed = 7;
  c.train.workers = 1;
  return c;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
}

// `rayonet ARGS...` as a child process, output and error into `log`; with `file_size_limit`
// (bytes), no file it writes may grow past it: writes fail with EFBIG (SIGXFSZ is ignored),
// as they fail with ENOSPC on a full disk.
pid_t start_tool(const std::vector<std::string>& args, const fs::path& log, rlim_t file_size_limit = RLIM_INFINITY) {
  std::vector<std::string> words = {RAYONET_TOOL};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  const std::string log_path = log.string();
  const pid_t pid = ::fork();
  if (pid == 0) {  // only async-signal-safe calls until exec
    const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) ::_exit(126);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    if (file_size_limit != RLIM_INFINITY) {
      const struct rlimit limit = {file_size_limit, file_size_limit};
      ::setrlimit(RLIMIT_FSIZE, &limit);
      ::signal(SIGXFSZ, SIG_IGN);
    }
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

// The exit status of a child: its code, or 128 + the signal that ended it.
int wait_for(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Whether the child has ended (then *code is its status), without waiting.
bool ended(pid_t pid, int* code) {
  int status = 0;
  if (::waitpid(pid, &status, WNOHANG) != pid) return false;
  *code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return true;
}

struct Result {
  int code = -1;
  double seconds = 0;
  std::string output;
};

Result run_tool(const std::vector<std::string>& args, const fs::path& log, rlim_t file_size_limit = RLIM_INFINITY) {
  const Clock::time_point t0 = Clock::now();
  Result r;
  r.code = wait_for(start_tool(args, log, file_size_limit));
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  r.output = read_bytes(log);
  return r;
}

// The highest step in a run's log (0: none yet); a torn last line is ignored.
std::int64_t logged_step(const fs::path& run) {
  std::int64_t step = 0;
  for (const nlohmann::json& r : MetricsLog((run / "log.jsonl").string()).read())
    if (r.contains("loss")) step = std::max(step, r["step"].get<std::int64_t>());
  return step;
}

std::size_t temporary_files(const fs::path& run) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(run)) n += e.path().filename().string().find(".tmp.") != std::string::npos;
  return n;
}

// Every tensor and metadata entry of two checkpoints, bitwise.
void expect_identical_checkpoints(const fs::path& a, const fs::path& b) {
  const TensorFile fa = load_safetensors(a.string()), fb = load_safetensors(b.string());
  ASSERT_EQ(fa.tensors.size(), fb.tensors.size()) << b;
  for (const HostTensor& t : fa.tensors) {
    const HostTensor* u = fb.find(t.name);
    ASSERT_NE(u, nullptr) << t.name;
    EXPECT_EQ(t.values, u->values) << b << ": " << t.name;
    EXPECT_EQ(t.ints, u->ints) << b << ": " << t.name;
  }
  EXPECT_EQ(fa.metadata, fb.metadata) << b;
}

class TrainingFaults : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::string(RAYONET_TOOL).empty() || !fs::exists(RAYONET_TOOL)) GTEST_SKIP() << "no rayonet tool";
    runs_ = dataset_.root() / "runs";
    fs::create_directories(runs_);
    config_path_ = (runs_ / "config.json").string();
    std::ofstream(config_path_) << to_json_text(fault_config());
  }
  std::vector<std::string> train(const fs::path& run, std::vector<std::string> extra) const {
    std::vector<std::string> a = {"train", "--data", dataset_.dir(), "--out", run.string()};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  // Every checkpoint in the run folder loads into the model, last.safetensors with its Adam state.
  void expect_checkpoints_load(const fs::path& run, const std::string& when) const {
    Context& ctx = testing::device();
    for (const char* name : {"last.safetensors", "best.safetensors"}) {
      const fs::path p = run / name;
      if (!fs::exists(p)) continue;
      ModelWeights w(ctx, fault_config().model);
      OptimizerState opt = OptimizerState::zeros(ctx, w);
      EXPECT_NO_THROW(load_checkpoint(ctx, p.string(), w, name[0] == 'l' ? &opt : nullptr)) << name << " " << when;
    }
  }
  testing::TinyDataset dataset_{2, 5, 3, 200};
  fs::path runs_;
  std::string config_path_;
};

}  // namespace

// Ten SIGKILLs, each at a seeded random moment: the run is let reach a random step of the log
// (or is killed during start-up, loading its checkpoint), then killed after a random share of
// a step's time more, which lands in a step, a validation or a checkpoint write. It is resumed
// with --resume (started anew when no checkpoint was written yet) until it finishes.
TEST_F(TrainingFaults, KilledAtRandomMomentsAndResumedEndsBitwiseAsTheUnbrokenRun) {
  const fs::path reference = runs_ / "reference", run = runs_ / "killed";
  const Result straight = run_tool(train(reference, {"--config", config_path_}), runs_ / "reference.txt");
  ASSERT_EQ(straight.code, 0) << straight.output;
  // Start-up alone: resuming the finished run (device, kernels from the cache, checkpoint).
  const Result startup = run_tool(train(reference, {"--resume"}), runs_ / "startup.txt");
  ASSERT_EQ(startup.code, 0) << startup.output;
  const std::int64_t steps = fault_config().train.steps;
  const double step_seconds = std::max(0.0, straight.seconds - startup.seconds) / static_cast<double>(steps);
  std::printf("unbroken run %.2f s, start-up %.2f s, %.3f s per step (with validation and checkpoints)\n",
              straight.seconds, startup.seconds, step_seconds);

  std::mt19937 rng(20261216);
  constexpr int kKills = 10;
  int kills = 0, during_start = 0, mid_write = 0, starts = 0;
  bool finished = false;
  while (!finished) {
    const bool resume = fs::exists(run / "last.safetensors");
    const std::vector<std::string> args = resume ? train(run, {"--resume"}) : train(run, {"--config", config_path_});
    const pid_t pid = start_tool(args, runs_ / ("attempt-" + std::to_string(starts++) + ".txt"));
    int code = -1;
    if (kills < kKills) {
      // One kill in five during start-up (and all once the run is near its end, so that no
      // kill comes after it finished); the others after one of the next three steps.
      const std::int64_t from = logged_step(run), last_target = steps - 4;
      const bool at_start = from + 1 > last_target || std::uniform_int_distribution<int>(0, 4)(rng) == 0;
      const std::int64_t target =
          at_start ? 0 : std::uniform_int_distribution<std::int64_t>(from + 1, std::min(from + 3, last_target))(rng);
      const double extra = std::uniform_real_distribution<double>(0, at_start ? startup.seconds : step_seconds)(rng);
      bool exited = false;
      if (!at_start)
        while (!(exited = ended(pid, &code)) && logged_step(run) < target)
          std::this_thread::sleep_for(std::chrono::milliseconds(2));
      if (!exited) {
        std::this_thread::sleep_for(std::chrono::duration<double>(extra));
        ::kill(pid, SIGKILL);
        code = wait_for(pid);
      }
      if (code == 128 + SIGKILL) {
        ++kills;
        during_start += at_start;
        mid_write += temporary_files(run) > 0;
        expect_checkpoints_load(run, "after kill " + std::to_string(kills));
        continue;
      }
    } else {
      code = wait_for(pid);
    }
    ASSERT_EQ(code, 0) << "run " << starts << ":\n" << read_bytes(runs_ / ("attempt-" + std::to_string(starts - 1) + ".txt"));
    finished = true;
  }
  std::printf("%d kills (%d during start-up, %d with a file write under way), %d starts\n", kills, during_start,
              mid_write, starts);
  EXPECT_EQ(kills, kKills);
  expect_identical_checkpoints(reference / "last.safetensors", run / "last.safetensors");
  expect_identical_checkpoints(reference / "best.safetensors", run / "best.safetensors");
  EXPECT_EQ(temporary_files(run), 0u) << "a resumed run removes what killed writes left";
  // Each step once in the log, as in the unbroken run.
  std::vector<std::int64_t> logged;
  for (const nlohmann::json& r : MetricsLog((run / "log.jsonl").string()).read())
    if (r.contains("loss")) logged.push_back(r["step"].get<std::int64_t>());
  ASSERT_EQ(logged.size(), static_cast<std::size_t>(steps));
  for (std::int64_t i = 0; i < steps; ++i) EXPECT_EQ(logged[static_cast<std::size_t>(i)], i + 1);
}

// A checkpoint write that fails for want of space (here: past RLIMIT_FSIZE, set below the
// checkpoint's size): the run stops with a non-zero exit and a message naming the file and
// what failed, and last.safetensors is bitwise the previous checkpoint and loads.
TEST_F(TrainingFaults, ACheckpointWriteThatFailsStopsTheRunAndKeepsThePreviousOne) {
  const fs::path run = runs_ / "full";
  const Result first = run_tool(train(run, {"--config", config_path_, "--steps", "4"}), runs_ / "first.txt");
  ASSERT_EQ(first.code, 0) << first.output;
  const fs::path last = run / "last.safetensors";
  const std::string before = read_bytes(last);
  ASSERT_FALSE(before.empty());
  // Steps 5 and 6 fit; the checkpoint of step 6 (checkpoint_every 2, no validation) cannot.
  const Result full = run_tool(train(run, {"--resume", "--steps", "8"}), runs_ / "full.txt", before.size() - 1);
  std::printf("%s\n", full.output.c_str());
  EXPECT_NE(full.code, 0);
  EXPECT_NE(full.code, 128 + SIGXFSZ) << "killed by SIGXFSZ rather than stopped by the failed write";
  EXPECT_NE(full.output.find("training stopped at step 6"), std::string::npos) << full.output;
  EXPECT_NE(full.output.find("cannot write '" + last.string() + "'"), std::string::npos) << full.output;
  EXPECT_NE(full.output.find("File too large"), std::string::npos) << full.output;
  EXPECT_NE(full.output.find("keeps its previous content"), std::string::npos) << full.output;
  EXPECT_EQ(read_bytes(last), before) << "the previous checkpoint changed";
  EXPECT_EQ(temporary_files(run), 0u) << "the failed write left its temporary file";
  expect_checkpoints_load(run, "after the failed write");
  EXPECT_EQ(load_safetensors(last.string()).metadata.at("training_step"), "4");
}

// A last.safetensors cut short, or with one byte changed in its data or its header, is
// refused on --resume by an error naming it; the run is neither restarted nor overwritten.
TEST_F(TrainingFaults, ACorruptCheckpointIsRefusedOnResume) {
  const fs::path run = runs_ / "corrupt";
  const Result first = run_tool(train(run, {"--config", config_path_, "--steps", "2"}), runs_ / "first.txt");
  ASSERT_EQ(first.code, 0) << first.output;
  const fs::path last = run / "last.safetensors";
  const std::string good = read_bytes(last), log = read_bytes(run / "log.jsonl");
  std::uint64_t header = 0;
  std::memcpy(&header, good.data(), 8);
  struct Case {
    const char* what;
    std::string bytes;
  };
  std::vector<Case> cases = {{"cut short", good.substr(0, good.size() / 2)},
                             {"a byte changed in the data", good},
                             {"a byte changed in the header", good}};
  cases[1].bytes[8 + header + (good.size() - 8 - header) / 2] ^= static_cast<char>(0x10);
  const std::size_t step_entry = good.find("\"training_step\":\"2\"");
  ASSERT_LT(step_entry, 8 + header);
  const std::size_t step_digit = step_entry + 17;
  cases[2].bytes[step_digit] = '3';  // still valid JSON, a plausible step
  for (const Case& c : cases) {
    write_bytes(last, c.bytes);
    const Result r = run_tool(train(run, {"--resume"}), runs_ / "resume.txt");
    EXPECT_NE(r.code, 0) << c.what << ":\n" << r.output;
    EXPECT_NE(r.output.find("'" + last.string() + "' is not a valid safetensors file"), std::string::npos)
        << c.what << ":\n" << r.output;
    EXPECT_EQ(read_bytes(last), c.bytes) << c.what << ": the checkpoint was overwritten";
    EXPECT_EQ(read_bytes(run / "log.jsonl"), log) << c.what << ": the run was touched";
  }
  write_bytes(last, good);
  const Result resumed = run_tool(train(run, {"--resume", "--steps", "3"}), runs_ / "resume.txt");
  EXPECT_EQ(resumed.code, 0) << resumed.output;
}

}  // namespace rayonet

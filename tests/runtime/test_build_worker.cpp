// ProgramCache::prebuild with worker processes: the rayonet tool compiles into the disk cache,
// the parent loads those binaries and they run; a worker that cannot start or dies leaves
// the work to the parent, and a program that fails to compile still reports its log.
#include <filesystem>
#include <thread>

#include "runtime/build_worker.hpp"
#include "runtime/kernel_sources.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

// Sets the worker command for one test and clears it after.
struct WorkerCommand {
  explicit WorkerCommand(std::vector<std::string> command) { set_build_worker_command(std::move(command)); }
  ~WorkerCommand() { set_build_worker_command({}); }
};

const std::vector<ProgramRequest> kRequests = {{"selftest.cl", ""},
                                               {"pool.cl", "-DPOOL_K=2 -DPOOL_STRIDE=2 -DPOOL_PAD=0"},
                                               {"pool.cl", "-DPOOL_K=3 -DPOOL_STRIDE=1 -DPOOL_PAD=1"},
                                               {"concat.cl", ""}};

bool several_cores() { return std::thread::hardware_concurrency() >= 2; }

// Every request is built once, stored on disk, and its kernels run without another build.
void expect_built_and_runnable(Context& ctx) {
  EXPECT_EQ(ctx.programs().stats().builds, kRequests.size());
  for (const ProgramRequest& r : kRequests)
    EXPECT_TRUE(fs::exists(ctx.programs().disk_entry_path(kernel_source(r.source_name), r.options)));
  cl_kernel saxpy = ctx.kernel("selftest.cl", "saxpy");
  ctx.kernel("pool.cl", "maxpool2d_forward", kRequests[1].options);
  ctx.kernel("pool.cl", "maxpool2d_forward", kRequests[2].options);
  EXPECT_EQ(ctx.programs().stats().builds, kRequests.size());
  Buffer<float> x = ctx.upload(std::vector<float>{1, 2, 3, 4});
  Buffer<float> y = ctx.upload(std::vector<float>{10, 20, 30, 40});
  ctx.launch(saxpy, {4}, {}, 4, 2.0f, x, 0, y, 0);
  EXPECT_EQ(ctx.download(y), (std::vector<float>{12, 24, 36, 48}));
}

}  // namespace

TEST(BuildWorker, PrebuildSpreadsProgramsOverWorkerProcesses) {
  if (!several_cores()) GTEST_SKIP() << "one core: prebuild starts no workers";
  WorkerCommand command({RAYONET_TOOL, "build-worker"});
  const std::string dir = testing::fresh_temp_dir("workers");
  {
    Context ctx("", ContextOptions{dir, false});
    ctx.programs().prebuild(kRequests);
    EXPECT_GE(ctx.programs().stats().worker_builds, 1u);
    EXPECT_LT(ctx.programs().stats().worker_builds, kRequests.size());  // this process compiles its share
    expect_built_and_runnable(ctx);
  }
  fs::remove_all(dir);
}

TEST(BuildWorker, WorkersThatCannotStartOrDieLeaveTheWorkToThisProcess) {
  // A program that does not exist, and one that exits at once (a worker that died).
  for (const std::vector<std::string>& cmd :
       {std::vector<std::string>{"/nonexistent/rayonet", "build-worker"},
        std::vector<std::string>{"/bin/sh", "-c", "exit 0"}}) {
    SCOPED_TRACE(cmd[0]);
    WorkerCommand command(cmd);
    const std::string dir = testing::fresh_temp_dir("dead-workers");
    {
      Context ctx("", ContextOptions{dir, false});
      ctx.programs().prebuild(kRequests);
      EXPECT_EQ(ctx.programs().stats().worker_builds, 0u);
      expect_built_and_runnable(ctx);
    }
    fs::remove_all(dir);
  }
}

TEST(BuildWorker, AProgramThatFailsInAWorkerReportsTheCompilerLog) {
  WorkerCommand command({RAYONET_TOOL, "build-worker"});
  const std::string dir = testing::fresh_temp_dir("worker-error");
  {
    Context ctx("", ContextOptions{dir, false});
    const std::vector<ProgramRequest> broken = {{"pool.cl", "-DPOOL_K=undeclared_size_a -DPOOL_STRIDE=1 -DPOOL_PAD=0"},
                                                {"pool.cl", "-DPOOL_K=undeclared_size_b -DPOOL_STRIDE=1 -DPOOL_PAD=0"}};
    try {
      ctx.programs().prebuild(broken);
      FAIL() << "expected a BuildError";
    } catch (const BuildError& e) {
      EXPECT_NE(e.log().find("undeclared_size_"), std::string::npos) << e.log();
    }
  }
  fs::remove_all(dir);
}

}  // namespace rayonet

#include <filesystem>
#include <fstream>

#include "runtime/kernel_sources.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

static const char* kAddOne = "__kernel void add_one(__global float* x) { x[get_global_id(0)] += ONE; }\n";

static void run_add_one(Context& ctx, cl_kernel k) {
  Buffer<float> b = ctx.upload(std::vector<float>{1, 2, 3, 4});
  ctx.launch(k, {4}, {}, b);
  EXPECT_EQ(ctx.download(b), (std::vector<float>{2, 3, 4, 5}));
}

TEST(ProgramCache, SecondBuildHitsTheMemoryCache) {
  const std::string dir = testing::fresh_temp_dir("mem");
  Context ctx("", ContextOptions{dir, false});
  cl_kernel k1 = ctx.programs().kernel_from_source("add_one", kAddOne, "add_one", "-DONE=1.0f");
  cl_kernel k2 = ctx.programs().kernel_from_source("add_one", kAddOne, "add_one", "-DONE=1.0f");
  EXPECT_EQ(k1, k2);
  auto s = ctx.programs().stats();
  EXPECT_EQ(s.builds, 1u);
  EXPECT_EQ(s.memory_hits, 1u);
  run_add_one(ctx, k1);
  // Other options are another program.
  ctx.programs().kernel_from_source("add_one", kAddOne, "add_one", "-DONE=2.0f");
  EXPECT_EQ(ctx.programs().stats().builds, 2u);
  fs::remove_all(dir);
}

TEST(ProgramCache, NewContextLoadsTheBinaryFromDisk) {
  const std::string dir = testing::fresh_temp_dir("disk");
  {
    Context first("", ContextOptions{dir, false});
    first.programs().kernel_from_source("add_one", kAddOne, "add_one", "-DONE=1.0f");
    EXPECT_EQ(first.programs().stats().builds, 1u);
    EXPECT_TRUE(fs::exists(first.programs().disk_entry_path(kAddOne, "-DONE=1.0f")));
  }
  Context second("", ContextOptions{dir, false});
  cl_kernel k = second.programs().kernel_from_source("add_one", kAddOne, "add_one", "-DONE=1.0f");
  auto s = second.programs().stats();
  EXPECT_EQ(s.disk_hits, 1u);
  EXPECT_EQ(s.builds, 0u);
  run_add_one(second, k);
  // No temporary files are left behind by the atomic writes.
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
  fs::remove_all(dir);
}

TEST(ProgramCache, PrebuildCompilesDistinctProgramsOnceAndStoresThem) {
  const std::string dir = testing::fresh_temp_dir("prebuild");
  const std::vector<ProgramRequest> requests = {{"selftest.cl", ""},
                                                {"pool.cl", "-DPOOL_K=2 -DPOOL_STRIDE=2 -DPOOL_PAD=0"},
                                                {"selftest.cl", ""},
                                                {"pool.cl", "-DPOOL_K=3 -DPOOL_STRIDE=1 -DPOOL_PAD=1"}};
  {
    Context ctx("", ContextOptions{dir, false});
    ctx.programs().prebuild(requests);
    EXPECT_EQ(ctx.programs().stats().builds, 3u);  // the repeated request is built once
    for (const ProgramRequest& r : requests)
      EXPECT_TRUE(fs::exists(ctx.programs().disk_entry_path(kernel_source(r.source_name), r.options)));
    // The prebuilt programs serve kernels without another build, and they run.
    cl_kernel saxpy = ctx.kernel("selftest.cl", "saxpy");
    ctx.kernel("pool.cl", "maxpool2d_forward", requests[1].options);
    EXPECT_EQ(ctx.programs().stats().builds, 3u);
    Buffer<float> x = ctx.upload(std::vector<float>{1, 2, 3, 4});
    Buffer<float> y = ctx.upload(std::vector<float>{10, 20, 30, 40});
    ctx.launch(saxpy, {4}, {}, 4, 2.0f, x, 0, y, 0);
    EXPECT_EQ(ctx.download(y), (std::vector<float>{12, 24, 36, 48}));
    ctx.programs().prebuild(requests);  // all in memory: nothing to do
    EXPECT_EQ(ctx.programs().stats().builds, 3u);
  }
  Context second("", ContextOptions{dir, false});
  second.programs().prebuild(requests);
  EXPECT_EQ(second.programs().stats().builds, 0u);
  EXPECT_EQ(second.programs().stats().disk_hits, 3u);
  fs::remove_all(dir);
}

TEST(ProgramCache, CorruptDiskEntryIsRebuiltNotCrashedOn) {
  const std::string dir = testing::fresh_temp_dir("corrupt");
  std::string path;
  {
    Context first("", ContextOptions{dir, false});
    first.programs().kernel_from_source("add_one", kAddOne, "add_one", "-DONE=1.0f");
    path = first.programs().disk_entry_path(kAddOne, "-DONE=1.0f");
  }
  const auto size = fs::file_size(path);
  for (int damage = 0; damage < 3; ++damage) {
    if (damage == 0) {  // flip bytes in the payload
      std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(static_cast<std::streamoff>(size / 2));
      f.write("garbage!", 8);
    } else if (damage == 1) {  // truncate
      fs::resize_file(path, size / 3);
    } else {  // replace with nonsense
      std::ofstream(path, std::ios::binary | std::ios::trunc) << "not a program";
    }
    Context ctx("", ContextOptions{dir, false});
    cl_kernel k = ctx.programs().kernel_from_source("add_one", kAddOne, "add_one", "-DONE=1.0f");
    auto s = ctx.programs().stats();
    EXPECT_EQ(s.disk_rejects, 1u) << "damage " << damage;
    EXPECT_EQ(s.builds, 1u) << "damage " << damage;
    run_add_one(ctx, k);
    // The rebuilt entry replaced the corrupt one.
    Context again("", ContextOptions{dir, false});
    again.programs().kernel_from_source("add_one", kAddOne, "add_one", "-DONE=1.0f");
    EXPECT_EQ(again.programs().stats().disk_hits, 1u) << "damage " << damage;
  }
  fs::remove_all(dir);
}

TEST(ProgramCache, BrokenKernelErrorCarriesTheCompilerLog) {
  Context ctx("", ContextOptions{"off", false});
  const std::string broken =
      "__kernel void broken(__global float* x) {\n"
      "  x[get_global_id(0)] = undeclared_variable_xyz * 2.0f;\n"
      "}\n";
  try {
    ctx.programs().kernel_from_source("broken.cl", broken, "broken");
    FAIL() << "expected a BuildError";
  } catch (const BuildError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("broken.cl"), std::string::npos) << msg;
    EXPECT_NE(msg.find("undeclared_variable_xyz"), std::string::npos) << msg;
    EXPECT_NE(msg.find("error"), std::string::npos) << msg;
    EXPECT_NE(e.log().find("undeclared_variable_xyz"), std::string::npos);
  }
}

TEST(ProgramCache, UnknownKernelNameIsNamed) {
  Context& ctx = testing::device();
  try {
    ctx.kernel("selftest.cl", "no_such_kernel");
    FAIL();
  } catch (const ClError& e) {
    EXPECT_EQ(e.code(), CL_INVALID_KERNEL_NAME);
    EXPECT_NE(std::string(e.what()).find("no_such_kernel"), std::string::npos);
  }
}

TEST(ProgramCache, BaseOptionsFollowTheDeviceCVersion) {
  Context& ctx = testing::device();
  const DeviceInfo& d = ctx.device();
  const std::string& opts = ctx.programs().base_options();
  const std::string version = std::to_string(d.opencl_c_major * 100 + d.opencl_c_minor * 10);
  EXPECT_NE(opts.find("-DRAYONET_OPENCL_C_VERSION=" + version), std::string::npos) << opts;
  if (d.opencl_c_major == 1 && d.opencl_c_minor == 2) {
    EXPECT_NE(opts.find("-cl-std=CL1.2"), std::string::npos) << opts;
  }
}

TEST(KernelSources, EmbeddedAndOverriddenSourcesWithIncludes) {
  const auto names = kernel_source_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "selftest.cl"), names.end());
  EXPECT_NE(kernel_source("selftest.cl").find("__kernel void saxpy"), std::string::npos);
  EXPECT_THROW(kernel_source("no_such_file.cl"), Error);

  const std::string dir = testing::fresh_temp_dir("src");
  std::ofstream(dir + "/common.cl") << "#define TWO 2.0f\n";
  std::ofstream(dir + "/main.cl") << "#include \"common.cl\"\n#include \"common.cl\"\n__kernel void k() {}\n";
  setenv("RAYONET_KERNEL_DIR", dir.c_str(), 1);
  const std::string src = kernel_source("main.cl");
  unsetenv("RAYONET_KERNEL_DIR");
  EXPECT_NE(src.find("#define TWO 2.0f"), std::string::npos) << src;
  EXPECT_EQ(src.find("#define TWO"), src.rfind("#define TWO")) << "included twice:\n" << src;
  EXPECT_EQ(src.find("#include"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Profiler, CountsKernelCallsAndTime) {
  Context ctx("", ContextOptions{"off", true});
  cl_kernel k = ctx.kernel("selftest.cl", "saxpy");
  Buffer<float> x = ctx.upload(std::vector<float>(1000, 1.0f)), y = ctx.upload(std::vector<float>(1000, 0.0f));
  for (int i = 0; i < 3; ++i) ctx.launch(k, {1000}, {}, 1000, 1.0f, x, 0, y, 0);
  ctx.finish();
  bool found = false;
  for (const auto& e : ctx.profiler().entries()) {
    if (e.name == "saxpy") {
      found = true;
      EXPECT_EQ(e.calls, 3u);
      EXPECT_GE(e.total_ms, 0.0);
    }
  }
  EXPECT_TRUE(found);
  EXPECT_NE(ctx.profiler().table().find("saxpy"), std::string::npos);
  EXPECT_EQ(ctx.download(y), std::vector<float>(1000, 3.0f));
}

}  // namespace rayonet

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <unistd.h>

#include "runtime/device_profile.hpp"
#include "runtime/error.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

// RAYONET_DEVICE_PROFILE set (or unset, for nullopt) for one scope.
struct ProfileVariable : testing::ScopedVariable {
  explicit ProfileVariable(const std::optional<std::string>& value)
      : testing::ScopedVariable("RAYONET_DEVICE_PROFILE", value) {}
};

DeviceInfo fake_device(bool gpu, std::size_t max_group, std::uint64_t local_bytes) {
  DeviceInfo d;
  d.name = gpu ? "Some GPU" : "Some CPU";
  d.is_gpu = gpu;
  d.is_cpu = !gpu;
  d.max_work_group_size = max_group;
  d.local_mem_bytes = local_bytes;
  return d;
}

std::string write_file(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / ("rayonet_profile_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const fs::path path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

}  // namespace

TEST(DeviceProfile, ChosenFromDeviceInfo) {
  ProfileVariable unset(std::nullopt);
  const DeviceProfile cpu = choose_profile(fake_device(false, 4096, 4 << 20));
  EXPECT_EQ(cpu.device_class, "cpu");
  EXPECT_EQ(cpu.origin, "device type");
  EXPECT_EQ(cpu.gemm_local, 0);
  // The parameters every kernel had before profiles: the CPU path builds the same programs.
  EXPECT_EQ(cpu.norm_vec, 8);
  EXPECT_EQ(cpu.norm_rows_per_item, 64);
  EXPECT_EQ(cpu.reduce_lanes, 64);
  EXPECT_EQ(cpu.reduce_vec, 8);
  EXPECT_EQ(cpu.sample_rays_local, 16);
  // gemm_tiled's passes follow the vector registers: one pass of 8 rows with 16-float
  // vectors (or an unknown width), passes of 2 rows with 8-float ones.
  EXPECT_EQ(cpu.gemm_pass_rows, 8);
  DeviceInfo avx512 = fake_device(false, 4096, 4 << 20), avx2 = avx512;
  avx512.native_float_vector_width = 16;
  avx2.native_float_vector_width = 8;
  EXPECT_EQ(choose_profile(avx512).gemm_pass_rows, 8);
  EXPECT_EQ(choose_profile(avx2).gemm_pass_rows, 2);

  const DeviceProfile gpu = choose_profile(fake_device(true, 1024, 64 * 1024));
  EXPECT_EQ(gpu.device_class, "gpu");
  EXPECT_EQ(gpu.gemm_local, 1);
  EXPECT_EQ(gpu.gemm_mdimc, 16);
  EXPECT_EQ(gpu.gemm_mwg, 64);
  // A device with small work-groups or little __local memory gets the 8 x 8 groups.
  for (const DeviceInfo& small : {fake_device(true, 128, 64 * 1024), fake_device(true, 1024, 8 * 1024)}) {
    const DeviceProfile p = choose_profile(small);
    EXPECT_EQ(p.gemm_mdimc, 8);
    EXPECT_EQ(p.gemm_ndimc, 8);
    EXPECT_EQ(p.gemm_mwg, 32);
    EXPECT_NO_THROW(p.check(small, "test"));
  }
}

TEST(DeviceProfile, ForcedByTheVariable) {
  {
    ProfileVariable forced("gpu");
    const DeviceProfile p = choose_profile(fake_device(false, 4096, 4 << 20));
    EXPECT_EQ(p.device_class, "gpu");
    EXPECT_EQ(p.gemm_local, 1);
    EXPECT_EQ(p.origin, "RAYONET_DEVICE_PROFILE=gpu");
  }
  {
    ProfileVariable forced("cpu");
    const DeviceProfile p = choose_profile(fake_device(true, 1024, 64 * 1024));
    EXPECT_EQ(p.device_class, "cpu");
    EXPECT_EQ(p.gemm_local, 0);
  }
  // The Context takes its profile the same way.
  ProfileVariable forced("gpu");
  Context ctx(testing::device().device(), ContextOptions{"off"});
  EXPECT_EQ(ctx.profile().device_class, "gpu");
}

TEST(DeviceProfile, ReadFromAFile) {
  const std::string path =
      write_file("good.json", R"({"class": "gpu", "parameters": {"gemm_mwg": 32, "gemm_mdimc": 8, "norm_vec": 2}})");
  ProfileVariable forced(path);
  const DeviceProfile p = choose_profile(fake_device(false, 4096, 4 << 20));
  EXPECT_EQ(p.device_class, "gpu");
  EXPECT_EQ(p.origin, "file " + path);
  EXPECT_EQ(p.gemm_mwg, 32);
  EXPECT_EQ(p.gemm_mdimc, 8);
  EXPECT_EQ(p.norm_vec, 2);
  EXPECT_EQ(p.gemm_nwg, 64);  // not given: the class's value
  EXPECT_EQ(p.gemm_local, 1);
}

TEST(DeviceProfile, BadFilesGiveClearErrors) {
  const DeviceInfo cpu = fake_device(false, 4096, 4 << 20);
  const DeviceInfo small = fake_device(true, 64, 64 * 1024);
  const struct {
    const char* name;
    const char* text;
    const DeviceInfo& device;
    const char* message;
  } cases[] = {
      {"syntax.json", "{\"class\": \"gpu\",", cpu, "not valid JSON"},
      {"noclass.json", "{\"parameters\": {}}", cpu, "\"class\" string"},
      {"class.json", "{\"class\": \"fpga\"}", cpu, "unknown device class 'fpga'"},
      {"key.json", "{\"class\": \"cpu\", \"params\": {}}", cpu, "unknown key 'params'"},
      {"param.json", "{\"class\": \"cpu\", \"parameters\": {\"gemm_tm\": 4}}", cpu, "unknown parameter 'gemm_tm'"},
      {"float.json", "{\"class\": \"cpu\", \"parameters\": {\"norm_vec\": 4.5}}", cpu,
       "'norm_vec' must be a non-negative integer"},
      {"vec.json", "{\"class\": \"cpu\", \"parameters\": {\"norm_vec\": 3}}", cpu, "norm_vec and reduce_vec must be"},
      {"passes.json", "{\"class\": \"cpu\", \"parameters\": {\"gemm_pass_rows\": 3}}", cpu,
       "gemm_pass_rows must be 1, 2, 4 or 8"},
      {"divide.json", "{\"class\": \"gpu\", \"parameters\": {\"gemm_mwg\": 40}}", cpu, "multiple of gemm_mdimc"},
      {"group.json", "{\"class\": \"gpu\", \"parameters\": {\"gemm_mdimc\": 16, \"gemm_ndimc\": 16}}", small,
       "too large (the device allows 64"},
  };
  for (const auto& c : cases) {
    const std::string path = write_file(c.name, c.text);
    const std::string message = testing::error_of([&] { read_profile_file(path, c.device); });
    EXPECT_NE(message.find("device profile file " + path), std::string::npos) << message;
    EXPECT_NE(message.find(c.message), std::string::npos) << c.name << ": " << message;
  }
  const std::string missing = (fs::temp_directory_path() / "rayonet_no_such_profile.json").string();
  ProfileVariable forced(missing);
  const std::string message = testing::error_of([&] { choose_profile(cpu); });
  EXPECT_NE(message.find("device profile file " + missing + ": cannot be read"), std::string::npos) << message;
}

}  // namespace rayonet

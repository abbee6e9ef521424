// Tuning files: keyed by device, driver and rayonet version; loaded by choose_profile unless a
// profile is forced; a broken one is a clear error (read_tuning_file) or warning
// (choose_profile), never a crash.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "runtime/device_profile.hpp"
#include "runtime/tuning_file.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

DeviceInfo fake_cpu(const std::string& driver) {
  DeviceInfo d;
  d.name = "Some CPU";
  d.driver_version = driver;
  d.is_cpu = true;
  d.max_work_group_size = 4096;
  d.local_mem_bytes = 4 << 20;
  return d;
}

// RAYONET_CACHE_DIR at a fresh folder, and no forced profile, for one scope.
struct ScopedCache {
  fs::path dir = fs::temp_directory_path() / ("rayonet_tuning_test_" + std::to_string(getpid()));
  testing::ScopedVariable cache{"RAYONET_CACHE_DIR", dir.string()};
  testing::ScopedVariable unforced{"RAYONET_DEVICE_PROFILE", std::nullopt};
  ScopedCache() { fs::remove_all(dir); }
  ~ScopedCache() { fs::remove_all(dir); }
};

}  // namespace

TEST(TuningFile, KeyedByDeviceDriverAndVersion) {
  const ScopedCache cache;
  const std::string path = tuning_file_path(fake_cpu("3.1"));
  EXPECT_EQ(fs::path(path).parent_path(), cache.dir / "tuning");
  EXPECT_EQ(path, tuning_file_path(fake_cpu("3.1")));
  EXPECT_NE(path, tuning_file_path(fake_cpu("3.2")));
  DeviceInfo other = fake_cpu("3.1");
  other.name = "Another CPU";
  EXPECT_NE(path, tuning_file_path(other));

  // A file tuned under one driver is not picked up under the next.
  DeviceProfile tuned = cpu_profile(fake_cpu("3.1"));
  tuned.norm_vec = 4;
  write_tuning_file(fake_cpu("3.1"), tuned, nlohmann::json::object());
  EXPECT_EQ(choose_profile(fake_cpu("3.1")).norm_vec, 4);
  EXPECT_EQ(choose_profile(fake_cpu("3.2")).norm_vec, 8);
  EXPECT_EQ(choose_profile(fake_cpu("3.2")).origin, "device type");
}

TEST(TuningFile, LoadedUnlessAProfileIsForced) {
  const ScopedCache cache;
  const DeviceInfo device = fake_cpu("3.1");
  DeviceProfile tuned = cpu_profile(device);
  tuned.pointwise_local = 64;
  const std::string path = write_tuning_file(device, tuned, {{"note", "test"}});
  EXPECT_EQ(path, tuning_file_path(device));
  for (const fs::directory_entry& e : fs::directory_iterator(cache.dir / "tuning"))
    EXPECT_EQ(e.path().string(), path) << "a temporary file was left behind";

  const DeviceProfile loaded = choose_profile(device);
  EXPECT_EQ(loaded.pointwise_local, 64);
  EXPECT_EQ(loaded.origin, "tuning file " + path);
  EXPECT_EQ(loaded.parameters(), tuned.parameters());

  testing::ScopedVariable forced("RAYONET_DEVICE_PROFILE", "cpu");
  EXPECT_EQ(choose_profile(device).pointwise_local, 256);
  EXPECT_EQ(choose_profile(device).origin, "RAYONET_DEVICE_PROFILE=cpu");
}

TEST(TuningFile, BrokenFilesGiveClearErrors) {
  const ScopedCache cache;
  const DeviceInfo device = fake_cpu("3.1");
  const std::string path = write_tuning_file(device, cpu_profile(device), nlohmann::json::object());
  std::string text;
  {
    std::ifstream in(path);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const auto rewrite = [&](const std::string& t) { std::ofstream(path, std::ios::trunc) << t; };
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  const struct {
    std::string text, message;
  } cases[] = {
      {text.substr(0, text.size() / 2), "not valid JSON"},
      {"", "not valid JSON"},
      {replaced("\"driver_version\": \"3.1\"", "\"driver_version\": \"2.0\""),
       "written for driver_version \"2.0\", this one is \"3.1\""},
      {replaced("\"device\": \"Some CPU\"", "\"device\": \"Other\""), "written for device \"Other\""},
      {replaced("\"norm_vec\": 8", "\"norm_vec\": 3"), "norm_vec and reduce_vec must be"},
      {replaced("\"norm_vec\": 8", "\"norm_vek\": 8"), "unknown parameter 'norm_vek'"},
  };
  for (const auto& c : cases) {
    rewrite(c.text);
    const std::string message = testing::error_of([&] { read_tuning_file(path, device); });
    EXPECT_NE(message.find("tuning file " + path + ": "), std::string::npos) << message;
    EXPECT_NE(message.find(c.message), std::string::npos) << message;
  }

  // choose_profile warns, naming the file, and runs untuned.
  rewrite(text.substr(0, text.size() / 3));
  ::testing::internal::CaptureStderr();
  const DeviceProfile p = choose_profile(device);
  const std::string warning = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(p.origin, "device type");
  EXPECT_EQ(p.parameters(), cpu_profile(device).parameters());
  EXPECT_NE(warning.find("warning: tuning file " + path + ": not valid JSON"), std::string::npos) << warning;
}

}  // namespace rayonet

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <utility>

#include "core/io/npz.hpp"
#include "runtime/error.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

using testing::error_of;

// Written by tests/reference/make_onet_fixture.py: sphere0's cameras.npz is stored (np.savez),
// box0's is deflated (np.savez_compressed).
const std::string kOnet = std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/onet_tiny";
const std::string kStored = kOnet + "/99990002/sphere0/img_choy2016/cameras.npz";
const std::string kDeflated = kOnet + "/99990001/box0/img_choy2016/cameras.npz";


class NpzTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rayonet-npz-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A copy of `source` in the temporary folder.
  std::string copy(const std::string& source) const {
    const std::string path = (dir_ / fs::path(source).filename()).string();
    fs::copy_file(source, path, fs::copy_options::overwrite_existing);
    return path;
  }

  fs::path dir_;
};

}  // namespace

TEST_F(NpzTest, ListsAndReadsStoredAndDeflatedMembers) {
  for (const std::string& path : {kStored, kDeflated}) {
    SCOPED_TRACE(path);
    const NpzFile npz(path);
    EXPECT_EQ(npz.names(), (std::vector<std::string>{"camera_mat_0", "world_mat_0", "camera_mat_1", "world_mat_1"}));
    EXPECT_TRUE(npz.contains("world_mat_1"));
    EXPECT_TRUE(npz.contains("world_mat_1.npy"));
    EXPECT_FALSE(npz.contains("world_mat_2"));
    const NpyArray a = npz.read("camera_mat_0"), b = npz.read("camera_mat_0.npy");
    EXPECT_EQ(a.shape, (Shape{3, 3}));
    EXPECT_EQ(a.values, b.values);
    EXPECT_EQ(a.values[8], 1.0f);
  }
  EXPECT_EQ(NpzFile(kStored).read("world_mat_0").descr, "<f8");
  EXPECT_EQ(NpzFile(kDeflated).read("world_mat_0").descr, "<f4");
  // box0's view 0 is R = I, t = (0, 0, 2).
  EXPECT_EQ(NpzFile(kDeflated).read("world_mat_0").values,
            (std::vector<float>{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 2}));
}

TEST_F(NpzTest, MissingMemberIsNamed) {
  const std::string message = error_of([] { NpzFile(kStored).read("scale_mat_0"); });
  EXPECT_NE(message.find(kStored), std::string::npos) << message;
  EXPECT_NE(message.find("array 'scale_mat_0' is missing"), std::string::npos) << message;
  EXPECT_NE(message.find("camera_mat_0, world_mat_0"), std::string::npos) << message;
}

TEST_F(NpzTest, TruncatedOrNonZipFileIsNamed) {
  for (const std::string& source : {kStored, kDeflated}) {
    for (const bool half : {false, true}) {
      const std::string path = copy(source);
      // Cut into the end of central directory record, or half the archive away.
      fs::resize_file(path, half ? fs::file_size(path) / 2 : fs::file_size(path) - 30);
      const std::string message = error_of([&] { NpzFile npz(path); });
      EXPECT_NE(message.find("npz: '" + path + "' cannot be opened as a zip archive"), std::string::npos) << message;
    }
  }
  const std::string text = (dir_ / "text.npz").string();
  std::ofstream(text) << "not a zip archive\n";
  EXPECT_NE(error_of([&] { NpzFile npz(text); }).find(text), std::string::npos);
  EXPECT_NE(error_of([] { NpzFile npz("/nonexistent/a.npz"); }).find("cannot open '/nonexistent/a.npz'"),
            std::string::npos);
}

TEST_F(NpzTest, CorruptMemberDataIsNamed) {
  // Flip bits inside the first member's deflated bytes: the central directory stays intact, so
  // the archive opens, and reading that member fails its inflate or CRC check.
  const std::string path = copy(kOnet + "/99990001/box0/pointcloud.npz");
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    for (const std::streamoff at : {100, 101, 102, 103}) {
      f.seekg(at);
      const char c = static_cast<char>(f.get());
      f.seekp(at);
      f.put(static_cast<char>(~c));
    }
  }
  const NpzFile npz(path);
  ASSERT_EQ(npz.names().front(), "points");
  const std::string message = error_of([&] { npz.read("points"); });
  EXPECT_NE(message.find("'" + path + "' array 'points'"), std::string::npos) << message;
  EXPECT_EQ(npz.read("loc").shape, (Shape{3}));  // the other members still read
}

// A member whose headers claim 2 GiB uncompressed from a few hundred deflated bytes (written
// by make_onet_fixture.py): refused by name before anything is allocated.
TEST_F(NpzTest, ImplausibleUncompressedSizeIsRefused) {
  const std::string path = std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/onet_broken/huge_claim/points.npz";
  const NpzFile npz(path);
  const std::string message = error_of([&] { npz.read("points"); });
  EXPECT_NE(message.find("'" + path + "' array 'points' claims 2147483648 bytes uncompressed"), std::string::npos)
      << message;
  EXPECT_EQ(npz.read("loc").shape, (Shape{3}));
}

namespace {

// A one-member zip64 archive whose headers claim 100 GB uncompressed for `name`, deflated into
// two bytes (an empty deflate stream): a small hostile file.
std::string zip_claiming_100_gb(const std::string& name) {
  std::string out;
  const auto le = [&](std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
  };
  const std::uint64_t size = 100'000'000'000ull, compressed = 2;
  const auto header_tail = [&] {  // name, then the zip64 extra field (0x0001): both sizes
    out += name;
    le(0x0001, 2);
    le(16, 2);
    le(size, 8);
    le(compressed, 8);
  };
  for (const auto& [field, bytes] : std::initializer_list<std::pair<std::uint64_t, int>>{
           {0x04034b50, 4}, {45, 2}, {0, 2}, {8, 2}, {0, 4}, {0, 4},  // local header: version, flags, deflate, time, crc
           {0xffffffff, 4}, {0xffffffff, 4}, {name.size(), 2}, {20, 2}})  // sizes: in the zip64 field
    le(field, bytes);
  header_tail();
  out += std::string("\x03\x00", 2);
  const std::uint64_t central = out.size();
  for (const auto& [field, bytes] : std::initializer_list<std::pair<std::uint64_t, int>>{
           {0x02014b50, 4}, {45, 2}, {45, 2}, {0, 2}, {8, 2}, {0, 4}, {0, 4}, {0xffffffff, 4}, {0xffffffff, 4},
           {name.size(), 2}, {20, 2}, {0, 2}, {0, 2}, {0, 2}, {0, 4}, {0, 4}})  // ..., local header at 0
    le(field, bytes);
  header_tail();
  const std::uint64_t central_size = out.size() - central;
  for (const auto& [field, bytes] : std::initializer_list<std::pair<std::uint64_t, int>>{
           {0x06054b50, 4}, {0, 2}, {0, 2}, {1, 2}, {1, 2}, {central_size, 4}, {central, 4}, {0, 2}})
    le(field, bytes);
  return out;
}

}  // namespace

// 100 GB claimed by a 160-byte file: refused by name from the headers, before allocating.
TEST_F(NpzTest, HundredGigabyteClaimIsRefusedBeforeAllocating) {
  const std::string path = (dir_ / "claims_100_gb.npz").string();
  std::ofstream(path, std::ios::binary) << zip_claiming_100_gb("points.npy");
  const NpzFile npz(path);
  ASSERT_EQ(npz.names(), (std::vector<std::string>{"points"}));
  const std::string message = error_of([&] { npz.read("points"); });
  EXPECT_NE(message.find("'" + path + "' array 'points' claims 100000000000 bytes uncompressed from 2 compressed"),
            std::string::npos)
      << message;
}

}  // namespace rayonet

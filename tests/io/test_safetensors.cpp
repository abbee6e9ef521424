#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "core/io/atomic_file.hpp"
#include "core/io/safetensors.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace fs = std::filesystem;

class SafetensorsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rayonet-st-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  static TensorFile sample() {
    TensorFile f;
    f.metadata = {{"format", "pt"}, {"rayonet_version", "test"}};
    f.tensors.push_back({"a.weight", DType::F32, {2, 3}, {1, -2, 3.5f, 0, 1e-8f, -7}, {}});
    f.tensors.push_back({"b.half", DType::F16, {3}, {0.5f, -1.25f, 1000.0f}, {}});
    f.tensors.push_back({"c.num_batches_tracked", DType::I64, {}, {}, {42}});
    f.tensors.push_back({"d.empty", DType::F32, {0, 4}, {}, {}});
    return f;
  }

  // Writes a file with the given raw header and data, for corruption tests.
  void write_raw(const std::string& p, const std::string& header, const std::string& data,
                 std::uint64_t claimed = ~0ull) {
    std::ofstream out(p, std::ios::binary);
    const std::uint64_t n = claimed == ~0ull ? header.size() : claimed;
    out.write(reinterpret_cast<const char*>(&n), 8);
    out << header << data;
  }

  fs::path dir_;
};

TEST_F(SafetensorsTest, RoundTripsDtypesShapesAndMetadata) {
  save_safetensors(path("m.safetensors"), sample());
  const TensorFile f = load_safetensors(path("m.safetensors"));
  EXPECT_EQ(f.metadata.at("format"), "pt");
  ASSERT_EQ(f.tensors.size(), 4u);
  const HostTensor* a = f.find("a.weight");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->shape, (Shape{2, 3}));
  EXPECT_EQ(a->values, (std::vector<float>{1, -2, 3.5f, 0, 1e-8f, -7}));
  const HostTensor* b = f.find("b.half");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->dtype, DType::F16);
  EXPECT_EQ(b->values, (std::vector<float>{0.5f, -1.25f, 1000.0f}));  // exact in fp16
  const HostTensor* c = f.find("c.num_batches_tracked");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->shape, Shape{});
  EXPECT_EQ(c->ints, (std::vector<std::int64_t>{42}));
  EXPECT_EQ(f.find("d.empty")->numel(), 0);
  EXPECT_EQ(f.find("missing"), nullptr);
}

TEST_F(SafetensorsTest, RoundTripsU8BesideOtherDtypes) {
  TensorFile f = sample();
  HostTensor bits;
  bits.name = "bits";
  bits.dtype = DType::U8;
  bits.shape = {2, 3};
  bits.bytes = {0, 1, 127, 128, 200, 255};
  f.tensors.push_back(bits);
  HostTensor odd = bits;  // an odd byte count: the next file's data must stay consistent
  odd.name = "odd";
  odd.shape = {3};
  odd.bytes = {7, 8, 9};
  f.tensors.push_back(odd);
  save_safetensors(path("u8.safetensors"), f);
  const TensorFile g = load_safetensors(path("u8.safetensors"));
  ASSERT_EQ(g.tensors.size(), 6u);
  const HostTensor* b = g.find("bits");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->dtype, DType::U8);
  EXPECT_EQ(dtype_name(b->dtype), "U8");
  EXPECT_EQ(b->shape, (Shape{2, 3}));
  EXPECT_EQ(b->bytes, bits.bytes);
  EXPECT_TRUE(b->values.empty());
  EXPECT_EQ(g.find("odd")->bytes, odd.bytes);
  EXPECT_EQ(g.find("a.weight")->values, f.find("a.weight")->values);  // others unaffected

  bits.bytes.pop_back();  // fewer bytes than the shape needs
  TensorFile h;
  h.tensors.push_back(bits);
  EXPECT_THROW(save_safetensors(path("short-u8.safetensors"), h), Error);
  write_raw(path("u8-mismatch"), R"({"x":{"dtype":"U8","shape":[3],"data_offsets":[0,8]}})", std::string(8, '\0'));
  EXPECT_THROW(load_safetensors(path("u8-mismatch")), Error);
}

TEST_F(SafetensorsTest, HeaderIsAlignedJsonThatOtherReadersAccept) {
  save_safetensors(path("m.safetensors"), sample());
  std::ifstream in(path("m.safetensors"), std::ios::binary);
  std::uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), 8);
  EXPECT_EQ(n % 8, 0u);
  std::string header(n, '\0');
  in.read(header.data(), static_cast<std::streamsize>(n));
  EXPECT_NE(header.find("\"dtype\":\"F16\""), std::string::npos) << header;
  EXPECT_NE(header.find("\"data_offsets\":[0,24]"), std::string::npos) << header;
}

TEST_F(SafetensorsTest, WriterRejectsInconsistentTensors) {
  TensorFile f = sample();
  f.tensors.push_back(f.tensors[0]);
  EXPECT_THROW(save_safetensors(path("dup.safetensors"), f), Error);
  TensorFile g;
  g.tensors.push_back({"x", DType::F32, {2, 2}, {1, 2, 3}, {}});
  EXPECT_THROW(save_safetensors(path("short.safetensors"), g), Error);
  EXPECT_FALSE(fs::exists(path("short.safetensors")));
}

TEST_F(SafetensorsTest, CorruptFilesAreClearErrors) {
  save_safetensors(path("good.safetensors"), sample());
  const auto size = fs::file_size(path("good.safetensors"));
  fs::copy_file(path("good.safetensors"), path("trunc.safetensors"));
  fs::resize_file(path("trunc.safetensors"), size - 5);

  const std::string data8(8, '\0');
  write_raw(path("tiny"), "", "", 0);
  fs::resize_file(path("tiny"), 3);
  write_raw(path("hugelen"), "{}", "", 1ull << 40);
  write_raw(path("notjson"), "{\"a\": [1, 2", "");
  write_raw(path("array"), "[1, 2]", "");
  write_raw(path("dtype"), R"({"x":{"dtype":"BF16","shape":[4],"data_offsets":[0,8]}})", data8);
  write_raw(path("outside"), R"({"x":{"dtype":"F32","shape":[4],"data_offsets":[0,16]}})", data8);
  write_raw(path("mismatch"), R"({"x":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", data8);
  write_raw(path("overlap"),
            R"({"x":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"y":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
            data8);
  write_raw(path("negshape"), R"({"x":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", data8);
  write_raw(path("trailing"), R"({"x":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", data8);
  write_raw(path("nofields"), R"({"x":{"dtype":"F32"}})", data8);

  for (const char* name : {"trunc.safetensors", "tiny", "hugelen", "notjson", "array", "dtype", "outside", "mismatch",
                           "overlap", "negshape", "trailing", "nofields", "does-not-exist"}) {
    try {
      load_safetensors(path(name));
      ADD_FAILURE() << name << " loaded";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

// The checksum: a bit flipped anywhere in a file rayonet wrote, header or data, is an Error
// naming the file (without it, a flip inside the data would load as other numbers).
TEST_F(SafetensorsTest, EveryFlippedBitIsDetected) {
  save_safetensors(path("good.safetensors"), sample());
  std::string bytes;
  {
    std::ifstream in(path("good.safetensors"), std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  EXPECT_EQ(load_safetensors(path("good.safetensors")).metadata.count("rayonet_checksum"), 0u);
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    for (int bit : {0, 7}) {
      std::string changed = bytes;
      changed[i] = static_cast<char>(changed[i] ^ (1 << bit));
      std::ofstream(path("flipped.safetensors"), std::ios::binary) << changed;
      try {
        load_safetensors(path("flipped.safetensors"));
        ADD_FAILURE() << "bit " << bit << " of byte " << i << " of " << bytes.size() << " flipped: loaded";
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("flipped.safetensors"), std::string::npos) << e.what();
      }
    }
  }
}

// Files of other writers (PyTorch's safetensors) have no checksum and load as before.
TEST_F(SafetensorsTest, FilesWithoutAChecksumLoad) {
  write_raw(path("foreign"), R"({"__metadata__":{"format":"pt"},"x":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})",
            std::string(8, '\0'));
  const TensorFile f = load_safetensors(path("foreign"));
  EXPECT_EQ(f.metadata.at("format"), "pt");
  EXPECT_EQ(f.find("x")->values, (std::vector<float>{0, 0}));
}

// What a killed writer leaves (a temporary beside the target) is removed; the target and
// other files stay.
TEST_F(SafetensorsTest, InterruptedWritesAreRemoved) {
  const std::string p = path("last.safetensors");
  save_safetensors(p, sample());
  std::ofstream(path(".last.safetensors.tmp.123.0")) << "half";
  std::ofstream(path(".best.safetensors.tmp.123.1")) << "other file's";
  remove_interrupted_writes(p);
  EXPECT_FALSE(fs::exists(path(".last.safetensors.tmp.123.0")));
  EXPECT_TRUE(fs::exists(path(".best.safetensors.tmp.123.1")));
  EXPECT_EQ(load_safetensors(p).tensors.size(), 4u);
}

// Sizes a header declares are checked before anything is allocated for them: a shape whose
// element count passes 2^40 (or overflows 64 bits), a header length beyond the file.
TEST_F(SafetensorsTest, DeclaredSizesAreCheckedBeforeAllocating) {
  const std::string data4(4, '\0');
  write_raw(path("shape_2_31_squared"),
            R"({"x":{"dtype":"F32","shape":[2147483648,2147483648],"data_offsets":[0,4]}})", data4);
  write_raw(path("shape_2_120"),
            R"({"x":{"dtype":"I64","shape":[1099511627776,1099511627776,1099511627776],"data_offsets":[0,4]}})", data4);
  write_raw(path("header_past_the_end"), "{}", "", 4096);
  for (const char* name : {"shape_2_31_squared", "shape_2_120"}) {
    try {
      load_safetensors(path(name));
      ADD_FAILURE() << name << " loaded";
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(path(name)), std::string::npos) << message;
      EXPECT_NE(message.find("shape of 'x'"), std::string::npos) << message;
      EXPECT_NE(message.find("more than 2^40 elements"), std::string::npos) << message;
    }
  }
  try {
    load_safetensors(path("header_past_the_end"));
    ADD_FAILURE() << "header_past_the_end loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("header length 4096 exceeds the file"), std::string::npos) << e.what();
  }
}

TEST_F(SafetensorsTest, FailedWriteLeavesTheOldFileIntact) {
  const std::string p = path("keep.txt");
  write_file_atomically(p, [](std::ostream& out) { out << "old"; });
  EXPECT_THROW(write_file_atomically(p,
                                     [](std::ostream& out) {
                                       out << "half-written";
                                       throw Error("interrupted");
                                     }),
               Error);
  std::ifstream in(p);
  std::string content;
  in >> content;
  EXPECT_EQ(content, "old");
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1u);  // no temporary left behind
  EXPECT_THROW(write_file_atomically(path("no/such/dir/x"), [](std::ostream& out) { out << "x"; }), Error);
}

}  // namespace rayonet

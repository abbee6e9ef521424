#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/io/npy.hpp"
#include "runtime/error.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

using testing::error_of;

// Written by tests/reference/make_onet_fixture.py.
const std::string kNpyDir = std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/npy";


// A version 1.0 .npy file with the given header text and data bytes.
std::string npy_bytes(const std::string& header, const std::string& data, int major = 1) {
  std::string out = "\x93NUMPY";
  out += static_cast<char>(major);
  out += '\0';
  const std::size_t n = header.size();
  out += static_cast<char>(n & 0xff);
  out += static_cast<char>((n >> 8) & 0xff);
  if (major > 1) out += std::string(2, '\0');
  return out + header + data;
}

std::string floats(std::initializer_list<float> v) {
  return std::string(reinterpret_cast<const char*>(v.begin()), v.size() * sizeof(float));
}

}  // namespace

TEST(Npy, ReadsEveryDtypeOrderAndVersionAsNumpyWroteThem) {
  std::ifstream in(kNpyDir + "/expected.json");
  ASSERT_TRUE(in) << kNpyDir;
  const nlohmann::json expected = nlohmann::json::parse(in);
  ASSERT_EQ(expected.size(), 13u);
  for (const auto& [name, e] : expected.items()) {
    SCOPED_TRACE(name);
    const NpyArray a = load_npy(kNpyDir + "/" + name + ".npy");
    EXPECT_EQ(a.descr, e["descr"].get<std::string>());
    EXPECT_EQ(a.shape, e["shape"].get<Shape>());
    const auto& values = e["values"];
    ASSERT_EQ(static_cast<std::size_t>(a.numel()), values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (a.is_float()) EXPECT_EQ(a.values[i], static_cast<float>(values[i].get<double>())) << i;
      else if (a.type == NpyType::I32 || a.type == NpyType::I64)
        EXPECT_EQ(a.ints[i], values[i].get<std::int64_t>()) << i;
      else EXPECT_EQ(a.bytes[i], values[i].get<int>()) << i;
    }
  }
}

TEST(Npy, FortranOrderIsTransposedToCOrder) {
  const NpyArray c = load_npy(kNpyDir + "/f4.npy"), f = load_npy(kNpyDir + "/f4_fortran.npy");
  EXPECT_EQ(f.shape, (Shape{2, 3, 4}));
  EXPECT_EQ(f.values, c.values);
  EXPECT_EQ(f.values[1 * 12 + 2 * 4 + 3], 23 * 0.25f - 3);  // a[1, 2, 3] = index 23 * 0.25 - 3
  const NpyArray u = load_npy(kNpyDir + "/u1_fortran.npy");
  EXPECT_EQ(u.bytes, (std::vector<std::uint8_t>{0, 40, 80, 120, 160, 200}));
}

TEST(Npy, TypesAndScalars) {
  EXPECT_EQ(load_npy(kNpyDir + "/f2.npy").type, NpyType::F16);
  EXPECT_EQ(load_npy(kNpyDir + "/f8.npy").type, NpyType::F64);
  EXPECT_EQ(load_npy(kNpyDir + "/b1.npy").type, NpyType::Bool);
  const NpyArray s = load_npy(kNpyDir + "/scalar.npy");
  EXPECT_TRUE(s.shape.empty());
  ASSERT_EQ(s.values.size(), 1u);
  EXPECT_EQ(s.values[0], 0.75f);
  EXPECT_EQ(load_npy(kNpyDir + "/empty.npy").shape, (Shape{0, 3}));
}

TEST(Npy, RejectsUnsupportedDtypesByName) {
  const std::string big = error_of([] { load_npy(kNpyDir + "/big_endian.npy"); });
  EXPECT_NE(big.find("big_endian.npy"), std::string::npos) << big;
  EXPECT_NE(big.find("big-endian dtype '>f4'"), std::string::npos) << big;
  const std::string object = error_of([] { load_npy(kNpyDir + "/object.npy"); });
  EXPECT_NE(object.find("object.npy"), std::string::npos) << object;
  EXPECT_NE(object.find("object arrays"), std::string::npos) << object;
  const std::string structured = error_of([] { load_npy(kNpyDir + "/structured.npy"); });
  EXPECT_NE(structured.find("structured dtypes"), std::string::npos) << structured;
  const std::string complex = error_of([] { load_npy(kNpyDir + "/complex.npy"); });
  EXPECT_NE(complex.find("unsupported dtype '<c8'"), std::string::npos) << complex;
}

TEST(Npy, RejectsTruncatedFilesByName) {
  const fs::path dir = fs::temp_directory_path() / ("rayonet-npy-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "cut.npy").string();
  for (const std::uintmax_t size : {200u, 60u, 9u}) {  // in the data, in the header, in the prefix
    fs::copy_file(kNpyDir + "/f4.npy", path, fs::copy_options::overwrite_existing);
    fs::resize_file(path, size);
    const std::string message = error_of([&] { load_npy(path); });
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(size == 9 ? "not a .npy file" : "truncated"), std::string::npos) << message;
  }
  fs::remove_all(dir);
  EXPECT_NE(error_of([] { load_npy("/nonexistent/a.npy"); }).find("cannot open '/nonexistent/a.npy'"),
            std::string::npos);
}

// What a header declares is checked before it is acted on: a header length past the end of the
// file, a shape beyond 2^40 elements, brackets nested deep enough to exhaust the parser's stack.
TEST(Npy, DeclaredSizesAreCheckedBeforeAllocating) {
  const fs::path dir = fs::temp_directory_path() / ("rayonet-npy-sizes-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const auto rejects = [&](const std::string& name, const std::string& bytes, const std::string& why) {
    const std::string path = (dir / name).string();
    std::ofstream(path, std::ios::binary) << bytes;
    const std::string message = error_of([&] { load_npy(path); });
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(why), std::string::npos) << message;
  };
  std::string past_the_end = npy_bytes("{}", "", 2);
  past_the_end.replace(8, 4, "\xff\xff\xff\xff");  // a 4 GiB header in a 14-byte file
  rejects("past_the_end.npy", past_the_end, "the header needs 4294967295 bytes");
  rejects("shape_2_31_squared.npy",
          npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (2147483648, 2147483648)}", floats({1})),
          "'shape' has more than 2^40 elements");
  rejects("nested.npy", npy_bytes(std::string(30000, '(') + std::string(30000, ')'), "", 2), "nests deeper than 32");
  fs::remove_all(dir);
}

TEST(Npy, HeaderIsParsedAsAPythonDict) {
  // Keys in any order, either quote, spaces and trailing commas where Python allows them.
  const NpyArray a = parse_npy(npy_bytes("{ \"shape\" : ( 2 , ) , 'fortran_order':False,\"descr\":'<f4' , }\n",
                                         floats({1.5f, -2})),
                               "'mem'");
  EXPECT_EQ(a.shape, (Shape{2}));
  EXPECT_EQ(a.values, (std::vector<float>{1.5f, -2}));
  const NpyArray v2 =
      parse_npy(npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (), }", floats({3}), 2), "'v2'");
  EXPECT_EQ(v2.values, (std::vector<float>{3}));

  const auto rejects = [](const std::string& bytes, const std::string& why) {
    const std::string message = error_of([&] { parse_npy(bytes, "'x.npz' array 'a'"); });
    EXPECT_NE(message.find("'x.npz' array 'a'"), std::string::npos) << message;
    EXPECT_NE(message.find(why), std::string::npos) << message;
  };
  const std::string two = floats({1, 2});
  rejects(npy_bytes("{'descr': '<f4', 'fortran_order': False}", two), "has no 'shape'");
  rejects(npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), 'x': 1}", two), "unexpected key 'x'");
  rejects(npy_bytes("{'descr': '<f4', 'descr': '<f4', 'fortran_order': False, 'shape': (2,)}", two), "repeats");
  rejects(npy_bytes("{'descr': '<f4', 'fortran_order': 0, 'shape': (2,)}", two), "'fortran_order' is not");
  rejects(npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (2, -1)}", two), "non-negative");
  rejects(npy_bytes("{'descr': '<f4' 'fortran_order': False, 'shape': (2,)}", two), "expects ','");
  rejects(npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (2,)", two), "ends early");
  rejects(npy_bytes("{'descr': '<f4', 'fortran_order': Nope, 'shape': (2,)}", two), "unknown name 'Nope'");
  rejects(npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (2,)}", two + "x"), "size mismatch");
  rejects(npy_bytes("{'descr': '|b1', 'fortran_order': False, 'shape': (2,)}", std::string("\x01\x07", 2)),
          "byte value 7");
  rejects(npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (2,)}", two, 4), "format version 4.0");
  rejects("NUMPY-ish but not", "magic");
}

}  // namespace rayonet

// The .glb writer read back by an independent parser of the container (header, chunks,
// JSON through nlohmann_json): lengths, alignment, accessors, min/max, normals and the frame.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "core/geometry/mesh_io.hpp"
#include "rayonet/version.hpp"
#include "runtime/error.hpp"
#include "tests/geometry/shapes.hpp"

namespace rayonet {

namespace {

namespace fs = std::filesystem;

std::uint32_t u32_at(const std::string& bytes, std::size_t offset) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data() + offset);
  return p[0] | (p[1] << 8) | (p[2] << 16) | (std::uint32_t{p[3]} << 24);
}

// A .glb split into its parts, with every container rule of the spec checked on the way.
struct Glb {
  nlohmann::json json;
  std::string bin;
};

Glb parse_glb(const std::string& bytes) {
  Glb glb;
  EXPECT_GE(bytes.size(), 20u);
  if (bytes.size() < 20) return glb;
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  EXPECT_EQ(u32_at(bytes, 4), 2u);
  EXPECT_EQ(u32_at(bytes, 8), bytes.size());
  const std::uint32_t json_length = u32_at(bytes, 12);
  EXPECT_EQ(bytes.substr(16, 4), "JSON");
  EXPECT_EQ(json_length % 4, 0u);
  if (20 + json_length > bytes.size()) {
    ADD_FAILURE() << "JSON chunk runs past the file";
    return glb;
  }
  const std::string json = bytes.substr(20, json_length);
  const std::size_t end = json.find_last_not_of(' ');
  EXPECT_EQ(json[end], '}') << "the JSON chunk is padded with something other than spaces";
  glb.json = nlohmann::json::parse(json);
  const std::size_t bin_at = 20 + json_length;
  if (bin_at == bytes.size()) return glb;
  const std::uint32_t bin_length = u32_at(bytes, bin_at);
  EXPECT_EQ(bytes.substr(bin_at + 4, 4), std::string("BIN\0", 4));
  EXPECT_EQ(bin_length % 4, 0u);
  EXPECT_EQ(bin_at + 8 + bin_length, bytes.size());
  glb.bin = bytes.substr(bin_at + 8, bin_length);
  return glb;
}

// The floats or unsigned ints an accessor points at (tightly packed, as the writer makes them).
template <typename T>
std::vector<T> accessor_values(const Glb& glb, int index) {
  const nlohmann::json& a = glb.json["accessors"][index];
  const nlohmann::json& view = glb.json["bufferViews"][a["bufferView"].get<int>()];
  const std::size_t components = a["type"] == "VEC3" ? 3 : 1;
  const std::size_t count = a["count"].get<std::size_t>() * components;
  const std::size_t offset = view["byteOffset"].get<std::size_t>() + a.value("byteOffset", std::size_t{0});
  EXPECT_EQ(offset % 4, 0u);
  EXPECT_LE(offset + count * 4, view["byteOffset"].get<std::size_t>() + view["byteLength"].get<std::size_t>());
  EXPECT_LE(offset + count * 4, glb.bin.size());
  std::vector<T> values(count);
  if (offset + count * 4 <= glb.bin.size()) std::memcpy(values.data(), glb.bin.data() + offset, count * 4);
  return values;
}

class GlbTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rayonet-glb-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  Glb write_and_parse(const TriangleMesh& mesh) const {
    const std::string file = (dir_ / "mesh.GLB").string();
    write_mesh(file, mesh);
    std::ifstream in(file, std::ios::binary);
    return parse_glb(std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()));
  }

  fs::path dir_;
};

}  // namespace

TEST_F(GlbTest, HoldsTheMeshInGltfFrameWithMinMaxAndUnitNormals) {
  // An off-centre sphere, so that a wrong frame or min/max shows.
  TriangleMesh mesh = testing::make_icosphere(2, 0.3f);
  for (Eigen::Vector3f& v : mesh.vertices) v += Eigen::Vector3f(0.1f, 0.2f, 1.5f);
  const Glb glb = write_and_parse(mesh);
  const nlohmann::json& j = glb.json;
  ASSERT_TRUE(j.contains("accessors"));
  EXPECT_EQ(j["asset"]["version"], "2.0");
  EXPECT_EQ(j["asset"]["generator"], std::string("rayonet ") + RAYONET_VERSION);
  EXPECT_EQ(j["scene"], 0);
  EXPECT_EQ(j["scenes"][0]["nodes"], nlohmann::json::array({0}));
  EXPECT_EQ(j["nodes"][0]["mesh"], 0);
  ASSERT_EQ(j["buffers"].size(), 1u);
  EXPECT_EQ(j["buffers"][0]["byteLength"], glb.bin.size());
  EXPECT_FALSE(j["buffers"][0].contains("uri"));  // the BIN chunk
  const nlohmann::json& primitive = j["meshes"][0]["primitives"][0];
  EXPECT_EQ(primitive["mode"], 4);
  const int position = primitive["attributes"]["POSITION"], normal = primitive["attributes"]["NORMAL"],
            indices = primitive["indices"];
  for (int a : {position, normal}) {
    EXPECT_EQ(j["accessors"][a]["componentType"], 5126);
    EXPECT_EQ(j["accessors"][a]["type"], "VEC3");
    EXPECT_EQ(j["accessors"][a]["count"], mesh.vertices.size());
    EXPECT_EQ(j["bufferViews"][j["accessors"][a]["bufferView"].get<int>()]["target"], 34962);
  }
  EXPECT_EQ(j["accessors"][indices]["componentType"], 5125);
  EXPECT_EQ(j["accessors"][indices]["type"], "SCALAR");
  EXPECT_EQ(j["accessors"][indices]["count"], 3 * mesh.faces.size());
  EXPECT_EQ(j["bufferViews"][j["accessors"][indices]["bufferView"].get<int>()]["target"], 34963);

  const std::vector<float> p = accessor_values<float>(glb, position), n = accessor_values<float>(glb, normal);
  const std::vector<std::uint32_t> idx = accessor_values<std::uint32_t>(glb, indices);
  ASSERT_EQ(p.size(), 3 * mesh.vertices.size());
  std::vector<float> lo(3, 1e30f), hi(3, -1e30f);
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    // Camera frame (y down, z forward) to glTF's (y up, z toward the viewer).
    const Eigen::Vector3f v = mesh.vertices[i];
    EXPECT_EQ(p[3 * i], v.x());
    EXPECT_EQ(p[3 * i + 1], -v.y());
    EXPECT_EQ(p[3 * i + 2], -v.z());
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[3 * i + k]), hi[k] = std::max(hi[k], p[3 * i + k]);
    const Eigen::Vector3f ni(n[3 * i], n[3 * i + 1], n[3 * i + 2]);
    EXPECT_NEAR(ni.norm(), 1.0f, 1e-6f);
    // A sphere's normals point away from its centre, here (0.1, -0.2, -1.5).
    const Eigen::Vector3f radial =
        Eigen::Vector3f(p[3 * i], p[3 * i + 1], p[3 * i + 2]) - Eigen::Vector3f(0.1f, -0.2f, -1.5f);
    EXPECT_GT(ni.dot(radial.normalized()), 0.99f);
  }
  EXPECT_EQ(j["accessors"][position]["min"].get<std::vector<float>>(), lo);
  EXPECT_EQ(j["accessors"][position]["max"].get<std::vector<float>>(), hi);
  ASSERT_EQ(idx.size(), 3 * mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      ASSERT_LT(idx[3 * f + k], mesh.vertices.size());
      EXPECT_EQ(idx[3 * f + k], static_cast<std::uint32_t>(mesh.faces[f][k]));
    }
  // Counter-clockwise from outside in glTF's frame too: the faces' normals point outward.
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    Eigen::Vector3f c[3];
    for (int k = 0; k < 3; ++k) c[k] = Eigen::Vector3f(&p[3 * idx[3 * f + k]]);
    const Eigen::Vector3f centre = (c[0] + c[1] + c[2]) / 3 - Eigen::Vector3f(0.1f, -0.2f, -1.5f);
    EXPECT_GT((c[1] - c[0]).cross(c[2] - c[0]).dot(centre), 0) << "face " << f;
  }
}

TEST_F(GlbTest, NormalsAreAreaWeighted) {
  // A corner shared by a large face in the z = 0 plane and a small one in the x = 0 plane:
  // their area-weighted mean leans toward the large face's normal.
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}, {0, 0, 1}};
  mesh.faces = {{0, 1, 2}, {0, 3, 2}};  // normals (0, 0, 1) with area 8, (-1, 0, 0) with area 2
  const Glb glb = write_and_parse(mesh);
  ASSERT_TRUE(glb.json.contains("accessors"));
  const int normal = glb.json["meshes"][0]["primitives"][0]["attributes"]["NORMAL"];
  const std::vector<float> n = accessor_values<float>(glb, normal);
  const Eigen::Vector3f expected = Eigen::Vector3f(-2, 0, -8).normalized();  // (-2, 0, 8) with z flipped
  EXPECT_NEAR(n[0], expected.x(), 1e-6f);
  EXPECT_NEAR(n[1], expected.y(), 1e-6f);
  EXPECT_NEAR(n[2], expected.z(), 1e-6f);
}

TEST_F(GlbTest, EmptyMeshIsASceneWithoutMesh) {
  const Glb glb = write_and_parse(TriangleMesh{});
  EXPECT_EQ(glb.json["asset"]["version"], "2.0");
  EXPECT_EQ(glb.json["nodes"].size(), 1u);
  EXPECT_FALSE(glb.json["nodes"][0].contains("mesh"));
  EXPECT_FALSE(glb.json.contains("accessors"));
  EXPECT_TRUE(glb.bin.empty());
}

TEST_F(GlbTest, IndexOutOfRangeIsAnErrorNamingTheFile) {
  TriangleMesh mesh = testing::make_cube();
  mesh.faces[3][1] = 8;
  const std::string file = (dir_ / "bad.glb").string();
  try {
    write_mesh(file, mesh);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(file));
}

}  // namespace rayonet

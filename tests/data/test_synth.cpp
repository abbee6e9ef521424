#include <gtest/gtest.h>

#include <unistd.h>

#include <Eigen/Geometry>
#include <filesystem>

#include "core/data/random.hpp"
#include "core/data/synth.hpp"
#include "core/geometry/inside.hpp"
#include "core/geometry/mesh_io.hpp"
#include "runtime/error.hpp"

namespace rayonet::data {

namespace fs = std::filesystem;

namespace {

// Six times the enclosed volume: positive when the faces are oriented outwards.
double signed_volume6(const TriangleMesh& m) {
  double v = 0;
  for (const Eigen::Vector3i& f : m.faces) {
    const Eigen::Vector3d a = m.vertices[f[0]].cast<double>(), b = m.vertices[f[1]].cast<double>(),
                          c = m.vertices[f[2]].cast<double>();
    v += a.dot(b.cross(c));
  }
  return v;
}

}  // namespace

TEST(Synth, EveryCategoryIsWatertightOutwardAndNormalised) {
  for (const std::string& category : synth_categories())
    for (std::uint64_t seed = 0; seed < 8; ++seed) {
      SCOPED_TRACE(category + " seed " + std::to_string(seed));
      const TriangleMesh m = synth_mesh(category, seed);
      ASSERT_FALSE(m.empty());
      EXPECT_TRUE(is_watertight(m));
      EXPECT_GT(signed_volume6(m), 0);
      Eigen::Vector3f lo = m.vertices[0], hi = m.vertices[0];
      for (const Eigen::Vector3f& v : m.vertices) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
      EXPECT_NEAR((hi - lo).maxCoeff(), 1.0f, 1e-5f);
      EXPECT_LT(((hi + lo) / 2).norm(), 1e-5f);
    }
}

TEST(Synth, ChairIsOneSolidThatTheInsideTestSees) {
  const TriangleMesh chair = synth_mesh("chair", 3);
  const InsideTester tester(chair);
  ASSERT_TRUE(tester.watertight());
  // Below the seat between the legs is empty; the middle of the seat is solid.
  Eigen::Vector3f lo = chair.vertices[0], hi = chair.vertices[0];
  for (const Eigen::Vector3f& v : chair.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const auto occupancy = tester.contains({{0, lo.y() + 0.05f, 0}, {hi.x() - 0.01f, lo.y() + 0.05f, hi.z() - 0.01f}}, InsideMethod::RayParity, 1);
  EXPECT_EQ(occupancy[0], 0);  // between the legs
  EXPECT_EQ(occupancy[1], 1);  // inside a front leg
}

TEST(Synth, SameSeedSameMeshOtherSeedOtherMesh) {
  for (const std::string& category : synth_categories()) {
    const TriangleMesh a = synth_mesh(category, 42), b = synth_mesh(category, 42), c = synth_mesh(category, 43);
    EXPECT_EQ(a.vertices, b.vertices) << category;
    EXPECT_EQ(a.faces, b.faces) << category;
    EXPECT_NE(a.vertices, c.vertices) << category;
  }
  EXPECT_THROW(synth_mesh("sofa", 0), Error);
}

TEST(Synth, WritesObjFilesPerCategoryThatReadBack) {
  const fs::path dir = fs::temp_directory_path() / ("rayonet-synth-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  SynthOptions options;
  options.per_category = 2;
  options.seed = 7;
  options.categories = {"torus", "table"};
  const std::vector<std::string> paths = write_synth_dataset(dir.string(), options);
  ASSERT_EQ(paths.size(), 4u);
  EXPECT_TRUE(fs::exists(dir / "torus" / "0000.obj"));
  EXPECT_TRUE(fs::exists(dir / "table" / "0001.obj"));
  const TriangleMesh back = read_mesh((dir / "table" / "0001.obj").string());
  const TriangleMesh expected = synth_mesh("table", derive_seed(7, "table/0001"));
  EXPECT_EQ(back.faces.size(), expected.faces.size());
  EXPECT_TRUE(is_watertight(back));
  options.categories = {"sofa"};
  EXPECT_THROW(write_synth_dataset(dir.string(), options), Error);
  fs::remove_all(dir);
}

}  // namespace rayonet::data

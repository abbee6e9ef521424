#include <gtest/gtest.h>

#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <filesystem>
#include <map>
#include <numeric>
#include <set>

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

// Connected pieces of the surface (faces joined through shared vertex ids).
int pieces(const TriangleMesh& m) {
  std::vector<int> parent(m.vertices.size());
  std::iota(parent.begin(), parent.end(), 0);
  const auto root = [&](int v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const Eigen::Vector3i& f : m.faces) {
    parent[root(f[1])] = root(f[0]);
    parent[root(f[2])] = root(f[0]);
  }
  std::set<int> roots;
  for (const Eigen::Vector3i& f : m.faces) roots.insert(root(f[0]));
  return static_cast<int>(roots.size());
}

Eigen::AlignedBox3f bounds(const TriangleMesh& m) {
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& v : m.vertices) box.extend(v);
  return box;
}

constexpr int kSeeds = 6;

// Every category that can be asked for: the 13 default ones, the demo model's two others
// (shelf, mug) and the primitives.
std::vector<std::string> all_categories() {
  std::vector<std::string> all = synth_categories();
  for (const std::string& c : synth_demo_categories())
    if (std::find(all.begin(), all.end(), c) == all.end()) all.push_back(c);
  all.insert(all.end(), synth_primitive_categories().begin(), synth_primitive_categories().end());
  return all;
}

// The meshes of seeds 0 .. kSeeds - 1, made once for all the tests here.
const TriangleMesh& mesh(const std::string& category, std::uint64_t seed) {
  static std::map<std::pair<std::string, std::uint64_t>, TriangleMesh> cache;
  auto it = cache.find({category, seed});
  if (it == cache.end()) it = cache.emplace(std::make_pair(category, seed), synth_mesh(category, seed)).first;
  return it->second;
}

}  // namespace

TEST(Synth, DefaultCategoriesAreShapeNetsThirteen) {
  EXPECT_EQ(synth_categories(), (std::vector<std::string>{"airplane", "bench", "cabinet", "car", "chair", "display",
                                                          "lamp", "loudspeaker", "rifle", "sofa", "table",
                                                          "telephone", "vessel"}));
  EXPECT_EQ(synth_demo_categories(),
            (std::vector<std::string>{"chair", "table", "sofa", "shelf", "lamp", "mug", "car", "airplane"}));
  EXPECT_EQ(synth_primitive_categories(), (std::vector<std::string>{"box", "ellipsoid", "cylinder", "torus"}));
}

TEST(Synth, EveryCategoryIsOneWatertightOutwardNormalisedPiece) {
  for (const std::string& category : all_categories())
    for (std::uint64_t seed = 0; seed < kSeeds; ++seed) {
      SCOPED_TRACE(category + " seed " + std::to_string(seed));
      const TriangleMesh& m = mesh(category, seed);
      ASSERT_FALSE(m.empty());
      EXPECT_TRUE(is_watertight(m));
      EXPECT_GT(signed_volume6(m), 0);
      EXPECT_EQ(pieces(m), 1);  // no part came loose or vanished into pieces (thin poles, legs)
      const Eigen::AlignedBox3f box = bounds(m);
      EXPECT_NEAR(box.sizes().maxCoeff(), 1.0f, 1e-5f);
      EXPECT_LT(box.center().norm(), 1e-5f);
    }
}

TEST(Synth, SdfMeshesHaveModerateTriangleCounts) {
  for (const std::string category :
       {"table", "lamp", "mug", "car", "airplane", "loudspeaker", "rifle", "telephone", "vessel"})
    for (std::uint64_t seed = 0; seed < kSeeds; ++seed) {
      SCOPED_TRACE(category + " seed " + std::to_string(seed));
      const std::size_t faces = mesh(category, seed).faces.size();
      EXPECT_LT(faces, 80000u);
      EXPECT_GT(faces, 12u);  // at least a box's worth (four-legged tables are exact boxes)
    }
  // A rounded design is sampled finely enough to be smooth.
  EXPECT_GT(mesh("mug", 0).faces.size(), 2000u);
  EXPECT_GT(mesh("airplane", 0).faces.size(), 2000u);
}

TEST(Synth, CategoriesVaryWithinThemselves) {
  for (const std::string& category : all_categories()) {
    if (std::find(synth_primitive_categories().begin(), synth_primitive_categories().end(), category) !=
        synth_primitive_categories().end())
      continue;
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(2), hi = Eigen::Vector3f::Constant(-1);
    std::set<std::size_t> face_counts;
    for (std::uint64_t seed = 0; seed < kSeeds; ++seed) {
      const Eigen::Vector3f sizes = bounds(mesh(category, seed)).sizes();
      lo = lo.cwiseMin(sizes);
      hi = hi.cwiseMax(sizes);
      face_counts.insert(mesh(category, seed).faces.size());
    }
    // Long thin designs (rifles) vary less in absolute terms: a quarter of their own size will do.
    const float relative = ((hi - lo).array() / hi.array()).maxCoeff();
    EXPECT_TRUE((hi - lo).maxCoeff() > 0.1f || relative > 0.25f)
        << category << ": bounding-box proportions hardly change (" << (hi - lo).maxCoeff() << ", " << relative << ")";
    EXPECT_GE(face_counts.size(), 3u) << category;
  }
}

TEST(Synth, MugIsHollowWithAHandleLoop) {
  for (std::uint64_t seed = 0; seed < 3; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const TriangleMesh& mug = mesh("mug", seed);
    // One handle: genus 1, V - E + F = 0 (E = 3F / 2 on a closed surface).
    EXPECT_EQ(static_cast<long>(mug.vertices.size()) - static_cast<long>(mug.faces.size()) / 2, 0);
    const Eigen::AlignedBox3f box = bounds(mug);
    const float axis_x = box.min().x() + box.sizes().z() / 2;  // the handle lies towards +x
    const InsideTester tester(mug);
    ASSERT_TRUE(tester.watertight());
    // The axis at 60% height (the cavity), near the bottom (solid), and a line at that height
    // from the side opposite the handle to the axis, which crosses the wall.
    const float y = box.min().y() + 0.6f * box.sizes().y();
    std::vector<Eigen::Vector3f> points = {{axis_x, y, 0}, {axis_x, box.min().y() + 0.01f, 0}};
    for (int i = 0; i < 50; ++i) points.emplace_back(box.min().x() + (axis_x - box.min().x()) * i / 50, y, 0);
    const auto inside = tester.contains(points, InsideMethod::RayParity, 1);
    EXPECT_EQ(inside[0], 0);                                         // the cavity
    EXPECT_EQ(inside[1], 1);                                         // the bottom
    EXPECT_GT(std::count(inside.begin() + 2, inside.end(), 1), 0);  // the wall opposite the handle
  }
}

TEST(Synth, ChairIsOneSolidThatTheInsideTestSees) {
  const TriangleMesh& chair = mesh("chair", 3);
  const InsideTester tester(chair);
  ASSERT_TRUE(tester.watertight());
  // Below the seat between the legs is empty; the middle of the seat is solid.
  Eigen::Vector3f lo = chair.vertices[0], hi = chair.vertices[0];
  for (const Eigen::Vector3f& v : chair.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  // From the front corner inwards along the diagonal, just above the floor, some point is in
  // a leg (legs may be inset from the seat's edges).
  std::vector<Eigen::Vector3f> points = {{0, lo.y() + 0.05f, 0}};
  for (int i = 1; i <= 20; ++i) points.emplace_back(hi.x() - 0.005f * i, lo.y() + 0.02f, hi.z() - 0.005f * i);
  const auto occupancy = tester.contains(points, InsideMethod::RayParity, 1);
  EXPECT_EQ(occupancy[0], 0);  // between the legs
  EXPECT_GT(std::count(occupancy.begin() + 1, occupancy.end(), 1), 0);  // inside a front leg
}

TEST(Synth, SameSeedSameMeshOtherSeedOtherMesh) {
  for (const std::string& category : all_categories()) {
    const TriangleMesh a = synth_mesh(category, 42), b = synth_mesh(category, 42), c = synth_mesh(category, 43);
    EXPECT_EQ(a.vertices, b.vertices) << category;
    EXPECT_EQ(a.faces, b.faces) << category;
    EXPECT_NE(a.vertices, c.vertices) << category;
  }
  EXPECT_THROW(synth_mesh("spaceship", 0), Error);
}

TEST(Synth, EveryFaceHasAMaterialAndPartsDiffer) {
  for (const std::string& category : all_categories())
    for (std::uint64_t seed = 0; seed < 3; ++seed) {
      SCOPED_TRACE(category + " seed " + std::to_string(seed));
      const SynthObject object = synth_object(category, seed);
      EXPECT_EQ(object.mesh.faces, mesh(category, seed).faces);  // the same shape as synth_mesh
      ASSERT_EQ(object.appearance.face_material.size(), object.mesh.faces.size());
      ASSERT_FALSE(object.appearance.materials.empty());
      for (const int m : object.appearance.face_material) {
        ASSERT_GE(m, 0);
        ASSERT_LT(m, static_cast<int>(object.appearance.materials.size()));
      }
    }
  // Designs of several parts give their faces several materials.
  for (const std::string category : {"chair", "cabinet", "rifle", "vessel", "display"}) {
    std::set<int> used;
    for (std::uint64_t seed = 0; seed < 3; ++seed)
      for (const int m : synth_object(category, seed).appearance.face_material) used.insert(m);
    EXPECT_GE(used.size(), 2u) << category;
  }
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
  // The appearance file beside the mesh matches the faces read back.
  const Appearance look = read_appearance(appearance_path((dir / "table" / "0001.obj").string()), back.faces.size());
  EXPECT_EQ(look.face_material, synth_object("table", derive_seed(7, "table/0001")).appearance.face_material);
  EXPECT_THROW(read_appearance(appearance_path((dir / "table" / "0001.obj").string()), back.faces.size() + 1), Error);
  options.categories = {"spaceship"};
  EXPECT_THROW(write_synth_dataset(dir.string(), options), Error);
  fs::remove_all(dir);
}

}  // namespace rayonet::data

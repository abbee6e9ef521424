// The extrusion baselines of `rayonet eval --baseline` (core/eval/extrusion_baseline) on real
// prepared objects seen face-on, where their answers are known. Per ray: a ray meets a box or a
// sphere in one interval, so extruding between its true nearest and farthest depth gives the
// shape back (IoU near 1, short of it only by the meshing's grid), and two boxes one behind the
// other get the gap between them filled (IoU about their volume over the block's, 0.6). The
// object's one range fills the silhouette's whole cone between the object's nearest and
// farthest depth, much more than a box or a sphere.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <filesystem>

#include "core/data/prepare.hpp"
#include "core/eval/extrusion_baseline.hpp"
#include "core/geometry/icosphere.hpp"
#include "core/geometry/mesh_io.hpp"
#include "core/geometry/ray_depth_range.hpp"
#include "core/geometry/rays.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

// An axis-aligned box's 12 triangles, each turned to face outwards.
void add_box(TriangleMesh& m, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  const int base = static_cast<int>(m.vertices.size());
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  const int quads[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  const Eigen::Vector3f centre = (lo + hi) / 2;
  for (const auto& q : quads)
    for (const Eigen::Vector3i& tri : {Eigen::Vector3i(q[0], q[1], q[2]), Eigen::Vector3i(q[0], q[2], q[3])}) {
      const Eigen::Vector3f a = m.vertices[base + tri[0]], b = m.vertices[base + tri[1]], c = m.vertices[base + tri[2]];
      const bool outward = (b - a).cross(c - a).dot((a + b + c) / 3 - centre) > 0;
      m.faces.push_back(outward ? Eigen::Vector3i(base + tri[0], base + tri[1], base + tri[2])
                                : Eigen::Vector3i(base + tri[0], base + tri[2], base + tri[1]));
    }
}

class ExtrusionBaseline : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("rayonet-extrude-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
    options_.reconstruct.resolution = 96;
    options_.reconstruct.grid_size = 128;
    options_.metrics.surface_samples = 20000;
  }
  void TearDown() override { fs::remove_all(root_); }

  // The mesh written as the object's source, prepared with one view from straight ahead (+z).
  data::DatasetObject prepare(const TriangleMesh& mesh) {
    const std::string source = (root_ / "mesh.obj").string();
    write_mesh(source, mesh);
    data::PrepareOptions o;
    o.views = 1;
    o.rays = 16;
    o.eval_points = 20000;
    o.threads = 2;
    o.ranges = {0, 0, 0, 0, 1.5, 1.5};
    data::prepare_object(mesh, (root_ / "object").string(), o, 3, source);
    return {"test", "object", (root_ / "object").string()};
  }

  Metrics score(const TriangleMesh& mesh, ExtrusionDepth range) {
    return evaluate_extrusion(prepare(mesh), options_, 128, FrustumDepths{}, range).metrics;
  }

  fs::path root_;
  EvalOptions options_;
};

}  // namespace

TEST_F(ExtrusionBaseline, PerRayGivesConvexShapesBackWhole) {
  TriangleMesh box;
  add_box(box, Eigen::Vector3f(-0.5f, -0.3f, -0.4f), Eigen::Vector3f(0.5f, 0.3f, 0.4f));
  const Metrics b = score(box, ExtrusionDepth::per_ray);
  EXPECT_FALSE(b.empty);
  EXPECT_GT(b.iou, 0.95);
  EXPECT_LT(b.chamfer_l1, 0.01);
  const Metrics s = score(icosphere(3), ExtrusionDepth::per_ray);
  EXPECT_GT(s.iou, 0.93);
  EXPECT_LT(s.chamfer_l1, 0.01);
}

TEST_F(ExtrusionBaseline, ObjectRangeKnowsNothingOfTheShapeInDepth) {
  // Seen in perspective, the silhouette's cone between the nearest and farthest depth is wider
  // than the object behind its front: a box becomes a truncated pyramid, a sphere a truncated
  // cone, each well below what the per-ray extrusion gives back.
  TriangleMesh box;
  add_box(box, Eigen::Vector3f(-0.5f, -0.3f, -0.4f), Eigen::Vector3f(0.5f, 0.3f, 0.4f));
  for (const TriangleMesh& mesh : {box, icosphere(3)}) {
    const Metrics object = score(mesh, ExtrusionDepth::object);
    const Metrics per_ray = score(mesh, ExtrusionDepth::per_ray);
    EXPECT_FALSE(object.empty);
    EXPECT_GT(object.iou, 0.4);
    EXPECT_LT(object.iou, 0.75);
    EXPECT_GT(per_ray.iou - object.iou, 0.2);
  }
}

TEST_F(ExtrusionBaseline, FillsTheGapBetweenPartsOneBehindTheOther) {
  // Two slabs 0.3 deep, 0.4 apart along the view: the extrusion is about the 1-deep block
  // around them (a little less: the back slab looks smaller than the front one), IoU about 0.6.
  TriangleMesh slabs;
  add_box(slabs, Eigen::Vector3f(-0.5f, -0.5f, -0.5f), Eigen::Vector3f(0.5f, 0.5f, -0.2f));
  add_box(slabs, Eigen::Vector3f(-0.5f, -0.5f, 0.2f), Eigen::Vector3f(0.5f, 0.5f, 0.5f));
  const Metrics m = score(slabs, ExtrusionDepth::per_ray);
  EXPECT_GT(m.iou, 0.55);
  EXPECT_LT(m.iou, 0.72);
}

TEST_F(ExtrusionBaseline, DepthRangesOfABoxFaceOn) {
  TriangleMesh box;
  add_box(box, Eigen::Vector3f(-0.2f, -0.2f, -0.2f), Eigen::Vector3f(0.2f, 0.2f, 0.2f));
  const Camera camera = camera_from_viewpoint(0, 0, 1.5);
  const RayDepthRanges r = ray_depth_ranges(box, camera, 65);
  const int centre = 32 * 65 + 32, corner = 0;
  ASSERT_TRUE(r.hit(centre));
  EXPECT_NEAR(r.near[centre], 1.3f, 1e-5f);  // the front face at z = 0.2 faces the camera at 1.5
  EXPECT_NEAR(r.far[centre], 1.7f, 1e-5f);
  EXPECT_FALSE(r.hit(corner));
  EXPECT_THROW(ray_depth_ranges(box, camera, 1), Error);
}

TEST_F(ExtrusionBaseline, NeedsTheSourceMesh) {
  TriangleMesh box;
  add_box(box, Eigen::Vector3f(-0.5f, -0.3f, -0.4f), Eigen::Vector3f(0.5f, 0.3f, 0.4f));
  const data::DatasetObject object = prepare(box);
  fs::remove(root_ / "mesh.obj");
  EXPECT_THROW(evaluate_extrusion(object, options_, 128, FrustumDepths{}, ExtrusionDepth::object), Error);
}

}  // namespace rayonet

// Evaluation of a prepared object (core/eval/evaluate, core/data/dataset): the camera-frame mesh
// is taken to the object frame with the right view's camera, errors name the file, and the
// whole path image -> network -> mesh -> metrics runs with a tiny model.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/data/prepare.hpp"
#include "core/data/synth.hpp"
#include "core/eval/evaluate.hpp"
#include "core/geometry/inside.hpp"
#include "core/geometry/marching_cubes.hpp"
#include "runtime/error.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

// A chair prepared with two views (asymmetric, so the wrong camera gives a poor score).
class EvalPreparedObject : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rayonet-eval-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    data::PrepareOptions o;
    o.views = 2;
    o.rays = 16;
    o.eval_points = 20000;
    data::prepare_object(mesh_, dir_.string(), o, 7);
    object_ = {"chair", "x", dir_.string()};
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Marching cubes of the chair's occupancy on a 64^3 grid of view `view`'s camera frame, the
  // cube of side 1.2 about the object's origin: the kind of mesh a reconstruction is.
  TriangleMesh camera_frame_mesh(int view) const {
    const Camera camera = view_camera(object_, data::load_object_rays(object_), view);
    const int n = 64;
    const double half = 0.6, step = 2 * half / (n - 1);
    const Eigen::Vector3d origin = camera.to_camera(Eigen::Vector3d::Zero()) - Eigen::Vector3d::Constant(half);
    std::vector<Eigen::Vector3f> object_points;
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
          object_points.push_back(camera.to_object(origin + step * Eigen::Vector3d(i, j, k)).cast<float>());
    const std::vector<std::uint8_t> inside = InsideTester(mesh_).contains(object_points);
    ScalarGrid grid(n, n, n);
    for (std::size_t i = 0; i < inside.size(); ++i) grid.values[i] = inside[i];
    MarchingCubesOptions mc;
    mc.iso = 0.5f;
    TriangleMesh m = marching_cubes(grid, mc);
    for (Eigen::Vector3f& v : m.vertices) v = (origin + step * v.cast<double>()).cast<float>();
    return m;
  }

  const TriangleMesh mesh_ = data::synth_mesh("chair", 4);
  fs::path dir_;
  data::DatasetObject object_;
};

}  // namespace

// The grid is 0.019 apart and the field binary: the surface lies within half a cell (0.0095)
// of the true one, so Chamfer-L1 < 0.01 and most samples are within tau = 0.01 (F > 0.9);
// the chair's slats and legs are only a few cells thick, which costs IoU (0.87 here, > 0.8
// asked), and the faces of a binary field are staircase-like, 45-degree chamfers included
// (NC 0.87, > 0.8 asked). With the other view's camera the chair lands turned: IoU 0.07.
TEST_F(EvalPreparedObject, CameraFrameMeshScoresWellOnlyWithItsOwnView) {
  const TriangleMesh m = camera_frame_mesh(1);
  ASSERT_FALSE(m.empty());
  MetricsOptions o;
  o.surface_samples = 20000;
  const Metrics right = evaluate_camera_mesh(m, object_, 1, o);
  EXPECT_FALSE(right.empty);
  EXPECT_GT(right.iou, 0.8);
  EXPECT_LT(right.chamfer_l1, 0.01);
  EXPECT_GT(right.normal_consistency, 0.8);
  EXPECT_GT(right.fscore, 0.9);
  const Metrics wrong = evaluate_camera_mesh(m, object_, 0, o);
  EXPECT_LT(wrong.iou, 0.5);
  EXPECT_GT(wrong.chamfer_l1, 2 * right.chamfer_l1);
}

TEST_F(EvalPreparedObject, MissingOrCorruptFilesAreNamed) {
  const TriangleMesh m = camera_frame_mesh(0);
  const auto message = [&](int view) {
    try {
      evaluate_camera_mesh(m, object_, view);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(2).find("cameras.safetensors"), std::string::npos) << message(2);  // only views 0 and 1
  fs::remove(dir_ / "surface.safetensors");
  EXPECT_NE(message(0).find("surface.safetensors"), std::string::npos) << message(0);
  std::ofstream((dir_ / "points.safetensors").string(), std::ios::trunc) << "not safetensors";
  EXPECT_NE(message(0).find("points.safetensors"), std::string::npos) << message(0);
  fs::copy_file(dir_ / "cameras.safetensors", dir_ / "points.safetensors", fs::copy_options::overwrite_existing);
  EXPECT_NE(message(0).find("points.safetensors' has no tensor 'points'"), std::string::npos) << message(0);
}

// Image -> tiny untrained network -> mesh -> metrics: it runs and every score is a number
// (an empty reconstruction takes the documented constants).
TEST_F(EvalPreparedObject, TinyModelEndToEnd) {
  Context& ctx = testing::device();
  RayONet net(ctx, ModelConfig::tiny());
  net.weights().initialize(ctx, 1);
  InferenceNetwork inference(ctx, net);
  EvalOptions o;
  o.reconstruct.resolution = 8;
  o.reconstruct.grid_size = 16;
  o.metrics.surface_samples = 2000;
  const ObjectEvaluation e = evaluate_object(ctx, inference, object_, o);
  EXPECT_EQ(e.metrics.empty, e.faces == 0);
  for (const MetricField& f : metric_fields()) EXPECT_TRUE(std::isfinite(e.metrics.*f.member)) << f.name;
  EXPECT_GE(e.metrics.iou, 0.0);
  EXPECT_LE(e.metrics.iou, 1.0);
  o.view = 5;
  EXPECT_THROW(evaluate_object(ctx, inference, object_, o), Error);
}

}  // namespace rayonet

// ShapeNet for the paper's protocol (core/data/shapenet): 3D-R2N2's camera metadata against
// hand-computed cameras and ONet's cameras.npz, the camera / normalisation conventions against
// ONet's points.npz, and prepare --onet into our format with bad models skipped and reported.
// Fixtures: tests/fixtures/shapenet_tiny, written by tests/reference/make_onet_fixture.py.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/LU>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/data/shapenet.hpp"
#include "core/eval/evaluate.hpp"
#include "core/geometry/inside.hpp"
#include "core/geometry/mesh_io.hpp"
#include "core/io/image.hpp"
#include "core/io/safetensors.hpp"
#include "runtime/error.hpp"
#include "tests/testing.hpp"

namespace rayonet::data {

namespace fs = std::filesystem;

namespace {

using testing::error_of;

const std::string kTree = std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/shapenet_tiny";
const std::string kOnet = kTree + "/onet", kMeshes = kTree + "/shapenet_v1", kRenderings = kTree + "/r2n2";
const std::string kCar = "02958343", kAirplane = "02691156";

OnetModel model(const std::string& category, const std::string& name, const std::string& root = kOnet) {
  return {category, name, root + "/" + category + "/" + name};
}

const std::vector<std::pair<std::string, std::string>>& fixture_models() {
  static const std::vector<std::pair<std::string, std::string>> m = {{kCar, "box0"}, {kAirplane, "sphere0"}};
  return m;
}

// The fixture's shapes in the normalised frame (what points.npz's occupancy was made from).
bool analytic_inside(const std::string& name, const Eigen::Vector3d& p) {
  if (name == "box0") return std::abs(p.x()) <= 0.5 && std::abs(p.y()) <= 0.2 / 0.6 && std::abs(p.z()) <= 0.1 / 0.6;
  return p.norm() <= 0.5;
}

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("rayonet-shapenet-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  std::string str(const std::string& sub = "") const { return (path_ / sub).string(); }

 private:
  fs::path path_;
};

}  // namespace

TEST(ShapeNet, ChoyViewpointHandComputed) {
  // Azimuth 0, elevation 0, ratio 0.8: the camera at (1.4, 0, 0) of the ShapeNet frame looks
  // down -x with +y up in the image: X_cam = (-z, -y, 1.4 - x).
  Camera c = camera_from_choy_viewpoint(0, 0, 0.8);
  Eigen::Matrix3d R;
  R << 0, 0, -1, 0, -1, 0, -1, 0, 0;
  EXPECT_TRUE(c.R.isApprox(R, 1e-7)) << c.R;
  // Blender's stored camera rotation carries 4.4e-8 of float noise (as ONet's cameras.npz).
  EXPECT_NEAR((c.t - Eigen::Vector3d(0, 0, 1.4)).norm(), 0, 1e-7);
  EXPECT_DOUBLE_EQ(c.K(0, 0), 149.84375);
  EXPECT_DOUBLE_EQ(c.K(0, 2), 68.5);
  // The point (0, 0.2, -0.1) is at camera (0.1, -0.2, 1.4): pixel x = 149.84375 * 0.1 / 1.4 + 68.5,
  // y = 68.5 - 149.84375 * 0.2 / 1.4 (up is up).
  const Eigen::Vector2d pixel = c.project(c.to_camera({0, 0.2, -0.1}));
  EXPECT_NEAR(pixel.x(), 68.5 + 149.84375 * 0.1 / 1.4, 1e-5);
  EXPECT_NEAR(pixel.y(), 68.5 - 149.84375 * 0.2 / 1.4, 1e-5);

  // Azimuth 90, elevation 30, ratio 0.8: the centre is 1.4 (0, sin 30, cos 30) = (0, 0.7, 1.2124),
  // on +z, above; the origin projects to the image centre; +y goes up in the image.
  c = camera_from_choy_viewpoint(90, 30, 0.8);
  const Eigen::Vector3d centre = -(c.R.transpose() * c.t);
  EXPECT_NEAR((centre - Eigen::Vector3d(0, 0.7, 1.4 * std::sqrt(3.0) / 2)).norm(), 0, 1e-7) << centre.transpose();
  EXPECT_NEAR((c.R * c.R.transpose() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  EXPECT_NEAR(c.R.determinant(), 1, 1e-12);
  const Eigen::Vector2d o = c.project(c.to_camera(Eigen::Vector3d::Zero()));
  EXPECT_NEAR(o.x(), 68.5, 1e-5);
  EXPECT_NEAR(o.y(), 68.5, 1e-5);
  EXPECT_LT(c.project(c.to_camera({0, 0.1, 0})).y(), 68.5);
  // +x is on the image's right when looking from +z with y up.
  EXPECT_GT(c.project(c.to_camera({0.1, 0, 0})).x(), 68.5);
  const Eigen::Vector3d vp = viewpoint_of(c);
  EXPECT_NEAR(vp[0], 0, 1e-5);  // our convention: azimuth 0 on +z
  EXPECT_NEAR(vp[1], 30, 1e-5);
  EXPECT_NEAR(vp[2], 1.4, 1e-9);
}

TEST(ShapeNet, RenderingMetadataGivesOnetCameras) {
  for (const auto& [category, name] : fixture_models()) {
    SCOPED_TRACE(name);
    const std::vector<Camera> choy =
        load_choy_rendering_metadata(kRenderings + "/" + category + "/" + name + "/rendering/rendering_metadata.txt");
    const std::vector<Camera> onet = load_onet_cameras(model(category, name));
    ASSERT_EQ(choy.size(), 3u);
    ASSERT_EQ(choy.size(), onet.size());
    // cameras.npz is float64; the .npy reader keeps floats (float32), hence 1e-6 and not less.
    for (std::size_t v = 0; v < choy.size(); ++v) {
      EXPECT_NEAR((choy[v].K - onet[v].K).norm(), 0, 1e-9);
      EXPECT_NEAR((choy[v].R - onet[v].R).norm(), 0, 1e-6) << v;
      EXPECT_NEAR((choy[v].t - onet[v].t).norm(), 0, 1e-6) << v;
    }
    const OnetViews views = load_onet_views(model(category, name), kRenderings);
    EXPECT_EQ(fs::path(views.images[2]).filename(), "02.png");
    EXPECT_EQ(read_image(views.images[2]).width, 137);
  }
}

TEST(ShapeNet, RenderingMetadataErrorsNameFileAndLine) {
  const TempDir dir;
  const auto message_for = [&](const std::string& text) {
    const std::string path = dir.str("rendering_metadata.txt");
    std::ofstream(path) << text;
    return error_of([&] { load_choy_rendering_metadata(path); });
  };
  std::string m = message_for("30 25 0 0.8 25\n30 25 0 0.8\n");
  EXPECT_NE(m.find(dir.str("rendering_metadata.txt") + "' line 2: expected 5 numbers"), std::string::npos) << m;
  m = message_for("30 25 12 0.8 25\n");
  EXPECT_NE(m.find("line 1: in-plane rotation"), std::string::npos) << m;
  m = message_for("30 x 0 0.8 25\n");
  EXPECT_NE(m.find("'x' is not a number"), std::string::npos) << m;
  m = message_for("\n");
  EXPECT_NE(m.find("holds no views"), std::string::npos) << m;
}

// The convention test: every points.npz point, taken into each view's camera frame with the
// file's world_mat and loc / scale (X_cam = R (scale p + loc) + t), gets its ray coordinates by
// SPEC 2 (u = (f x / z + 1) / 2, depth z); our ray-space mapping must bring (u, v, z) back to p,
// and our inside test of the ShapeNet mesh there must agree with points.npz's occupancy.
TEST(ShapeNet, RaySpaceOccupancyOfOnetPointsAgreesWithTheInsideTest) {
  for (const auto& [category, name] : fixture_models()) {
    SCOPED_TRACE(name);
    const OnetModel m = model(category, name);
    const OnetPoints points = load_onet_points(m);
    const OnetNormalisation& n = points.normalisation;
    TriangleMesh mesh = read_mesh(shapenet_mesh_path(kMeshes, m));
    for (Eigen::Vector3f& v : mesh.vertices) v = (v - Eigen::Vector3f(n.loc[0], n.loc[1], n.loc[2])) / n.scale;
    const InsideTester tester(mesh);
    const std::size_t P = points.occupancy.size();
    for (const Camera& camera : load_onet_cameras(m)) {
      const double f = camera.normalized_focal();
      std::vector<float> mapped;
      double worst = 0;
      std::size_t in_frustum = 0;
      for (std::size_t i = 0; i < P; ++i) {
        const Eigen::Vector3d p(points.points[3 * i], points.points[3 * i + 1], points.points[3 * i + 2]);
        const Eigen::Vector3d x = camera.R * (n.scale * p + Eigen::Vector3d(n.loc[0], n.loc[1], n.loc[2])) + camera.t;
        const Eigen::Vector2d uv((f * x.x() / x.z() + 1) / 2, (f * x.y() / x.z() + 1) / 2);
        in_frustum += uv.x() >= 0 && uv.x() <= 1 && uv.y() >= 0 && uv.y() <= 1 && x.z() >= 0.63 && x.z() <= 2.16;
        RaySampling at_depth;
        at_depth.d_min = at_depth.d_max = x.z();
        at_depth.count = 1;
        const std::vector<float> q = onet_ray_sample_points(camera, n, {uv}, at_depth);
        worst = std::max(worst, (Eigen::Vector3d(q[0], q[1], q[2]) - p).norm());
        mapped.insert(mapped.end(), q.begin(), q.end());
      }
      EXPECT_LT(worst, 1e-5);
      EXPECT_GT(in_frustum, P * 9 / 10);  // the object's box lies in the image and depth range
      const std::vector<std::uint8_t> ours = tester.contains(mapped.data(), P, InsideMethod::WindingNumber, 2);
      std::size_t agree = 0, inside = 0;
      for (std::size_t i = 0; i < P; ++i) {
        agree += ours[i] == points.occupancy[i];
        inside += points.occupancy[i];
      }
      EXPECT_GT(inside, P / 20);
      EXPECT_GT(static_cast<double>(agree) / P, 0.99) << agree << " of " << P;
    }
    // The same points with the normalisation left out (the mesh taken as already normalised)
    // disagree: the test can tell the frames apart.
    const InsideTester raw(read_mesh(shapenet_mesh_path(kMeshes, m)));
    const std::vector<std::uint8_t> wrong = raw.contains(points.points.data(), P, InsideMethod::WindingNumber, 2);
    std::size_t agree = 0;
    for (std::size_t i = 0; i < P; ++i) agree += wrong[i] == points.occupancy[i];
    EXPECT_LT(static_cast<double>(agree) / P, 0.95);
  }
}

TEST(ShapeNet, PrepareOnetWritesOurFormat) {
  const TempDir dir;
  OnetPrepareOptions o;
  o.meshes = kMeshes;
  o.rays = 400;
  o.seed = 3;
  o.threads = 2;
  std::vector<std::string> failures;
  const PrepareSummary s = prepare_onet_dataset(kOnet, dir.str("out"), o, [&](const ObjectResult& r, int, int) {
    if (r.status == ObjectResult::Status::Failed) failures.push_back(r.error);
  });
  EXPECT_EQ(s.prepared, 2);
  EXPECT_EQ(s.failed, 0) << (failures.empty() ? "" : failures[0]);
  const std::vector<DatasetObject> train = list_split(dir.str("out"), "train");
  ASSERT_EQ(train.size(), 2u);
  EXPECT_EQ(train[0].category, kAirplane);  // categories sorted: the papers' order
  for (const DatasetObject& object : train) {
    SCOPED_TRACE(object.model);
    const OnetModel m = model(object.category, object.model);
    const ObjectRays rays = load_object_rays(object);
    ASSERT_EQ(rays.views, 3);
    ASSERT_EQ(rays.rays, 400);
    const std::vector<Camera> cameras = load_onet_cameras(m);
    const EvalGroundTruth truth = load_eval_ground_truth(object);
    const OnetPoints points = load_onet_points(m);
    EXPECT_EQ(truth.points, points.points);
    EXPECT_EQ(truth.occupancy, points.occupancy);
    EXPECT_EQ(truth.surface_points, load_onet_pointcloud(m).points);
    EXPECT_FLOAT_EQ(static_cast<float>(truth.object_to_normalised_scale), points.normalisation.scale);
    EXPECT_FLOAT_EQ(static_cast<float>(truth.object_to_normalised_loc[1]), points.normalisation.loc[1]);
    // Every ray sample's stored occupancy against the analytic shape, and s = |t| of world_mat.
    std::size_t agree = 0, total = 0, inside = 0;
    for (int v = 0; v < rays.views; ++v) {
      EXPECT_NEAR(rays.scale(v), cameras[static_cast<std::size_t>(v)].t.norm(), 1e-6);
      const Camera camera = Camera::shapenet(cameras[static_cast<std::size_t>(v)].R, cameras[static_cast<std::size_t>(v)].t);
      std::vector<Eigen::Vector2d> uv;
      for (int r = 0; r < rays.rays; ++r)
        uv.emplace_back(rays.uv[2 * (static_cast<std::size_t>(v) * rays.rays + r)],
                        rays.uv[2 * (static_cast<std::size_t>(v) * rays.rays + r) + 1]);
      const std::vector<float> xyz = onet_ray_sample_points(camera, points.normalisation, uv);
      for (int r = 0; r < rays.rays; ++r) {
        for (int k = 0; k < rays.samples; ++k) {
          const std::size_t at = 3 * (static_cast<std::size_t>(r) * rays.samples + k);
          const bool truth_inside = analytic_inside(object.model, {xyz[at], xyz[at + 1], xyz[at + 2]});
          agree += truth_inside == static_cast<bool>(rays.occupied(v, r, k));
          inside += truth_inside;
          ++total;
        }
      }
    }
    EXPECT_GT(inside, total / 100);
    EXPECT_GT(static_cast<double>(agree) / total, 0.995) << agree << " of " << total;
    const Image image = read_image(view_image_path(object, 2));
    EXPECT_EQ(image.width, 137);
    std::ifstream meta(object.dir + "/meta.json");
    const nlohmann::json j = nlohmann::json::parse(meta);
    EXPECT_EQ(j["inside_test"], "winding_number");
    EXPECT_EQ(j["camera_frame"], "shapenet_original");
  }
  // ONet's lists kept, finished models only; a second run skips what is done.
  EXPECT_EQ(read_split_list(dir.str("out/" + kCar + "/test.lst")), std::vector<std::string>{"box0"});
  const PrepareSummary again = prepare_onet_dataset(kOnet, dir.str("out"), o);
  EXPECT_EQ(again.skipped, 2);
  EXPECT_EQ(again.prepared, 0);

  // The 3D-R2N2 renderings give the same cameras, hence the same rays (same seed).
  o.renderings = kRenderings;
  EXPECT_EQ(prepare_onet_dataset(kOnet, dir.str("r2n2"), o).prepared, 2);
  const DatasetObject a{kCar, "box0", dir.str("out/" + kCar + "/box0")}, b{kCar, "box0", dir.str("r2n2/" + kCar + "/box0")};
  EXPECT_EQ(load_object_rays(a).occupancy, load_object_rays(b).occupancy);
  EXPECT_EQ(load_object_rays(a).t, load_object_rays(b).t);

  // A meta.json whose object_to_normalised is not a frame is an error naming it.
  {
    std::ifstream in(b.dir + "/meta.json");
    nlohmann::json j = nlohmann::json::parse(in);
    j["object_to_normalised"]["scale"] = -1;
    std::ofstream(b.dir + "/meta.json") << j.dump();
  }
  const std::string bad_frame = error_of([&] { load_eval_ground_truth(b); });
  EXPECT_NE(bad_frame.find(b.dir + "/meta.json': object_to_normalised is not"), std::string::npos) << bad_frame;

  // An unfinished object: list_split names it, or hands it back for the caller to report.
  fs::remove(fs::path(a.dir) / "done");
  const std::string message = error_of([&] { list_split(dir.str("out"), "test"); });
  EXPECT_NE(message.find(kCar + "/box0"), std::string::npos) << message;
  std::vector<DatasetObject> incomplete;
  const std::vector<DatasetObject> finished = list_split(dir.str("out"), "test", {}, &incomplete);
  ASSERT_EQ(finished.size(), 1u);
  EXPECT_EQ(finished[0].model, "sphere0");
  ASSERT_EQ(incomplete.size(), 1u);
  EXPECT_EQ(incomplete[0].model, "box0");
  EXPECT_NE(error_of([&] { list_split(dir.str("out"), "test", {kCar}, &incomplete); }).find("no finished objects"),
            std::string::npos);
}

// The ShapeNet mesh placed in a view's camera frame (what a perfect reconstruction is) scores
// near-perfectly once taken through the camera and loc / scale; with another view's camera, or
// without loc / scale, it does not.
TEST(ShapeNet, CameraFrameMeshScoresInTheNormalisedFrame) {
  const OnetModel m = model(kCar, "box0");
  const EvalGroundTruth truth = load_onet_ground_truth(m);
  const std::vector<Camera> cameras = load_onet_cameras(m);
  const TriangleMesh original = read_mesh(shapenet_mesh_path(kMeshes, m));
  TriangleMesh in_camera = original;
  for (Eigen::Vector3f& v : in_camera.vertices) v = cameras[1].to_camera(v.cast<double>()).cast<float>();
  MetricsOptions o;
  o.surface_samples = 5000;
  o.threads = 2;
  const Metrics right = compute_metrics(camera_to_ground_truth_frame(in_camera, cameras[1], truth), truth, o);
  // IoU on 4000 exact points; the point cloud has only 1500 points over the box's area of
  // 2.4 (0.04 apart), which bounds Chamfer-L1 (0.016 here) and NC near edges (0.96).
  EXPECT_GT(right.iou, 0.99);
  EXPECT_LT(right.chamfer_l1, 0.025);
  EXPECT_GT(right.normal_consistency, 0.9);
  const Metrics wrong_view = compute_metrics(camera_to_ground_truth_frame(in_camera, cameras[0], truth), truth, o);
  EXPECT_LT(wrong_view.iou, 0.8);
  EXPECT_GT(wrong_view.chamfer_l1, 2 * right.chamfer_l1);
  EvalGroundTruth unnormalised = truth;
  unnormalised.object_to_normalised_loc = {0, 0, 0};
  unnormalised.object_to_normalised_scale = 1;
  EXPECT_LT(compute_metrics(camera_to_ground_truth_frame(in_camera, cameras[1], unnormalised), truth, o).iou, 0.8);
}

// A tree with every kind of bad model next to a good one: each is reported with the file it
// failed on, the good one is prepared, and the lists hold only it.
TEST(ShapeNet, PrepareOnetSkipsAndReportsBadModels) {
  const TempDir dir;
  const fs::path onet = dir.path() / "onet", meshes = dir.path() / "meshes";
  fs::copy(kOnet, onet, fs::copy_options::recursive);
  fs::copy(kMeshes, meshes, fs::copy_options::recursive);
  const fs::path good = onet / kCar / "box0";
  const auto clone = [&](const std::string& name) {
    fs::copy(good, onet / kCar / name, fs::copy_options::recursive);
    fs::copy(meshes / kCar / "box0", meshes / kCar / name, fs::copy_options::recursive);
    return onet / kCar / name;
  };
  fs::remove(clone("no_view") / "img_choy2016" / "001.jpg");
  const fs::path truncated = clone("truncated") / "points.npz";
  fs::resize_file(truncated, fs::file_size(truncated) / 2);
  const std::string broken = std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/onet_broken";
  fs::copy_file(broken + "/unpacked_occupancy/points.npz", clone("wrong_dtype") / "points.npz",
                fs::copy_options::overwrite_existing);
  fs::copy_file(broken + "/unpacked_occupancy/pointcloud.npz", clone("wrong_shape") / "pointcloud.npz",
                fs::copy_options::overwrite_existing);
  fs::copy_file(broken + "/huge_claim/points.npz", clone("huge") / "points.npz", fs::copy_options::overwrite_existing);
  clone("no_mesh");
  fs::remove_all(meshes / kCar / "no_mesh");
  std::ofstream(onet / kCar / "train.lst") << "box0\nno_view\ntruncated\nwrong_dtype\nwrong_shape\nhuge\nno_mesh\nabsent\n";

  OnetPrepareOptions o;
  o.meshes = meshes.string();
  o.rays = 50;
  o.threads = 2;
  std::map<std::string, std::string> errors;
  const PrepareSummary s = prepare_onet_dataset(onet.string(), dir.str("out"), o, [&](const ObjectResult& r, int, int) {
    if (r.status == ObjectResult::Status::Failed) errors[r.model] = r.error;
  });
  EXPECT_EQ(s.prepared, 2);  // box0 and the airplane
  EXPECT_EQ(s.failed, 7);
  const auto names = [&](const std::string& failed, const std::string& what) {
    SCOPED_TRACE(failed);
    ASSERT_TRUE(errors.count(failed));
    EXPECT_NE(errors[failed].find(what), std::string::npos) << errors[failed];
  };
  names("no_view", (onet / kCar / "no_view" / "img_choy2016" / "001.jpg").string());
  names("truncated", (onet / kCar / "truncated" / "points.npz").string());
  names("wrong_dtype", "array 'occupancies' is |b1");
  names("wrong_dtype", (onet / kCar / "wrong_dtype" / "points.npz").string());
  names("wrong_shape", (onet / kCar / "wrong_shape" / "pointcloud.npz").string() + "' has <f2 [16, 3] points but <f2 [8, 3] normals");
  names("huge", "claims 2147483648 bytes uncompressed");
  names("no_mesh", (meshes / kCar / "no_mesh" / "model.obj").string());
  names("absent", "train.lst but its folder '" + (onet / kCar / "absent").string() + "' is missing");
  EXPECT_EQ(read_split_list(dir.str("out/" + kCar + "/train.lst")), std::vector<std::string>{"box0"});
  EXPECT_FALSE(fs::exists(dir.path() / "out" / kCar / "no_view" / "done"));
}

TEST(ShapeNet, CategoryNamesInThePapersOrder) {
  EXPECT_EQ(shapenet_classes().size(), 13u);
  EXPECT_STREQ(shapenet_classes().front().name, "airplane");
  EXPECT_STREQ(shapenet_classes().back().name, "vessel");
  EXPECT_EQ(shapenet_category_rank("02691156"), 0);
  EXPECT_EQ(shapenet_category_rank("04530566"), 12);
  EXPECT_EQ(shapenet_category_rank("99990001"), 13);
  EXPECT_EQ(shapenet_category_name("03001627"), "chair");
  EXPECT_EQ(shapenet_category_name("99990001", {{"99990001", "box,cuboid"}}), "box");
  EXPECT_EQ(shapenet_category_name("chair"), "chair");
}

TEST(ShapeNet, OnetGroundTruthCarriesTheNormalisation) {
  const EvalGroundTruth g = load_onet_ground_truth(model(kCar, "box0"));
  EXPECT_EQ(g.occupancy.size(), 4000u);
  EXPECT_EQ(g.surface_points.size(), 3u * 1500);
  EXPECT_FLOAT_EQ(static_cast<float>(g.object_to_normalised_scale), 0.6f);
  EXPECT_FLOAT_EQ(static_cast<float>(g.object_to_normalised_loc[0]), 0.1f);
}

}  // namespace rayonet::data

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>

#include "core/data/onet_layout.hpp"
#include "core/io/image.hpp"
#include "runtime/error.hpp"
#include "tests/testing.hpp"

namespace rayonet::data {

namespace fs = std::filesystem;

namespace {

using testing::error_of;

// Written by tests/reference/make_onet_fixture.py; expected.json holds what the readers return.
const std::string kRoot = std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/onet_tiny";
const std::string kBox = "99990001", kSphere = "99990002";

const nlohmann::json& expected() {
  static const nlohmann::json e = [] {
    std::ifstream in(kRoot + "/expected.json");
    return nlohmann::json::parse(in);
  }();
  return e;
}

OnetModel model(const std::string& category, const std::string& name) {
  return {category, name, kRoot + "/" + category + "/" + name};
}

std::vector<float> floats(const nlohmann::json& values) {
  std::vector<float> out;
  for (const auto& v : values) out.push_back(static_cast<float>(v.get<double>()));
  return out;
}

std::vector<float> head(const std::vector<float>& v, std::size_t n) { return {v.begin(), v.begin() + n}; }


std::vector<std::string> names(const std::vector<OnetModel>& models) {
  std::vector<std::string> out;
  for (const auto& m : models) out.push_back(m.category + "/" + m.model);
  return out;
}

}  // namespace

TEST(OnetLayout, ReadsTheMetadataMap) {
  const auto names = read_onet_metadata(kRoot);
  EXPECT_EQ(names, (expected()["metadata"].get<std::map<std::string, std::string>>()));
  EXPECT_EQ(names.at(kBox), "box,cuboid");

  const fs::path dir = fs::temp_directory_path() / ("rayonet-onet-meta-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  EXPECT_TRUE(read_onet_metadata(dir.string()).empty());  // absent: no names
  std::ofstream(dir / "metadata.yaml") << "02691156:\n  id: 02691156\n  name: airplane\n";
  const std::string message = error_of([&] { read_onet_metadata(dir.string()); });
  EXPECT_NE(message.find((dir / "metadata.yaml").string()), std::string::npos) << message;
  fs::remove_all(dir);
}

TEST(OnetLayout, ListsASplitAndReportsMissingModels) {
  const OnetSplit test = list_onet_split(kRoot, "test");
  EXPECT_EQ(names(test.models), (std::vector<std::string>{kBox + "/box0", kSphere + "/sphere0"}));
  ASSERT_EQ(test.missing.size(), 1u);
  EXPECT_EQ(test.missing[0].category, kSphere);
  EXPECT_EQ(test.missing[0].model, "absent0");
  EXPECT_EQ(test.missing[0].dir, kRoot + "/" + kSphere + "/absent0");
  EXPECT_EQ(test.models[0].dir, kRoot + "/" + kBox + "/box0");

  const OnetSplit train = list_onet_split(kRoot, "train", {kSphere});
  EXPECT_EQ(names(train.models), (std::vector<std::string>{kSphere + "/sphere0"}));
  EXPECT_TRUE(train.missing.empty());

  EXPECT_NE(error_of([] { list_onet_split(kRoot, "val"); }).find("lists no models"), std::string::npos);
  EXPECT_NE(error_of([] { list_onet_split(kRoot, "nosuch"); }).find("has a nosuch.lst"), std::string::npos);
  EXPECT_NE(error_of([] { list_onet_split(kRoot, "test", {"00000000"}); }).find("00000000/test.lst"),
            std::string::npos);
  // Loading a missing model names the file it wanted.
  const std::string message = error_of([&] { load_onet_points(test.missing[0]); });
  const std::string wanted = "cannot open '" + kRoot + "/" + kSphere + "/absent0/points.npz'";
  EXPECT_NE(message.find(wanted), std::string::npos) << message;
}

TEST(OnetLayout, CamerasInPixelsFromEitherIntrinsicsForm) {
  Eigen::Matrix3d K_pixels;
  K_pixels << 149.84375, 0, 68.5, 0, 149.84375, 68.5, 0, 0, 1;
  for (const auto& [category, name] : {std::pair{kBox, "box0"}, std::pair{kSphere, "sphere0"}}) {
    SCOPED_TRACE(name);
    const std::vector<Camera> cameras = load_onet_cameras(model(category, name));
    const auto& views = expected()["models"][category + "/" + name]["views"];
    ASSERT_EQ(cameras.size(), views.size());
    for (std::size_t v = 0; v < cameras.size(); ++v) {
      EXPECT_TRUE(cameras[v].K.isApprox(K_pixels, 1e-6)) << cameras[v].K;  // sphere0's is stored normalised
      const std::vector<float> Rt = floats(views[v]["world_mat"]);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) EXPECT_EQ(cameras[v].R(r, c), Rt[4 * r + c]) << v;
        EXPECT_EQ(cameras[v].t(r), Rt[4 * r + 3]) << v;  // sphere0's view 1 is in Fortran order
      }
    }
  }
  // Hand-computed: box0's view 0 is R = I, t = (0, 0, 2). The original-frame point
  // (0.1, -0.2, 0) is at camera (0.1, -0.2, 2): pixel x = 149.84375 * 0.05 + 68.5 = 75.9921875,
  // y = 149.84375 * -0.1 + 68.5 = 53.515625 (y down, OpenCV axes).
  const Camera c = load_onet_cameras(model(kBox, "box0"))[0];
  const Eigen::Vector2d pixel = c.project(c.to_camera({0.1, -0.2, 0}));
  EXPECT_NEAR(pixel.x(), 75.9921875, 1e-9);
  EXPECT_NEAR(pixel.y(), 53.515625, 1e-9);
  EXPECT_DOUBLE_EQ(c.normalized_focal(), 2.1875);
  EXPECT_EQ(fs::path(onet_image_path(model(kBox, "box0"), 1)).filename(), "001.jpg");
  const Image image = read_image(onet_image_path(model(kBox, "box0"), 1));
  EXPECT_EQ(image.width, 137);
  EXPECT_EQ(image.height, 137);
}

TEST(OnetLayout, NormalisedFrameCameraSeesTheSameImage) {
  const OnetModel box = model(kBox, "box0");
  const OnetPointcloud cloud = load_onet_pointcloud(box);
  const OnetNormalisation& n = cloud.normalisation;
  for (const Camera& camera : load_onet_cameras(box)) {
    const Camera normalised = onet_camera_in_normalised_frame(camera, n);
    for (std::size_t i = 0; i < 50; ++i) {
      const Eigen::Vector3d p(cloud.points[3 * i], cloud.points[3 * i + 1], cloud.points[3 * i + 2]);
      const Eigen::Vector3d original = p * n.scale + Eigen::Vector3d(n.loc[0], n.loc[1], n.loc[2]);
      const Eigen::Vector2d a = camera.project(camera.to_camera(original));
      const Eigen::Vector2d b = normalised.project(normalised.to_camera(p));
      EXPECT_NEAR(a.x(), b.x(), 1e-6);
      EXPECT_NEAR(a.y(), b.y(), 1e-6);
    }
    const Eigen::Vector3d loc(n.loc[0], n.loc[1], n.loc[2]);
    EXPECT_NEAR(normalised.scale(), (camera.R * loc + camera.t).norm() / n.scale, 1e-9);
  }
}

TEST(OnetLayout, PointsWithUnpackedOccupancy) {
  for (const auto& [category, name] : {std::pair{kBox, "box0"}, std::pair{kSphere, "sphere0"}}) {
    SCOPED_TRACE(name);
    const auto& e = expected()["models"][category + "/" + name];
    const OnetPoints p = load_onet_points(model(category, name));
    const std::size_t count = e["points"].get<std::size_t>();  // box0: 2001, a partial last byte
    ASSERT_EQ(p.points.size(), 3 * count);
    ASSERT_EQ(p.occupancy.size(), count);
    EXPECT_EQ(std::accumulate(p.occupancy.begin(), p.occupancy.end(), 0), e["occupied"].get<int>());
    EXPECT_EQ(std::vector<int>(p.occupancy.begin(), p.occupancy.begin() + 16),
              e["occupancy_head"].get<std::vector<int>>());
    EXPECT_EQ(head(p.points, 6), floats(e["points_head"]));
    EXPECT_EQ(std::vector<float>(p.normalisation.loc.begin(), p.normalisation.loc.end()), floats(e["loc"]));
    EXPECT_EQ(p.normalisation.scale, static_cast<float>(e["scale"].get<double>()));
  }
}

TEST(OnetLayout, PointcloudWithNormals) {
  for (const auto& [category, name] : {std::pair{kBox, "box0"}, std::pair{kSphere, "sphere0"}}) {
    SCOPED_TRACE(name);
    const auto& e = expected()["models"][category + "/" + name];
    const OnetPointcloud c = load_onet_pointcloud(model(category, name));
    const std::size_t count = e["surface_points"].get<std::size_t>();
    ASSERT_EQ(c.points.size(), 3 * count);
    ASSERT_EQ(c.normals.size(), 3 * count);
    EXPECT_EQ(head(c.points, 6), floats(e["surface_head"]));
    EXPECT_EQ(head(c.normals, 6), floats(e["normals_head"]));
    EXPECT_EQ(c.normalisation.scale, static_cast<float>(e["scale"].get<double>()));
  }
}

TEST(OnetLayout, RejectsMalformedFilesByName) {
  const std::string broken = std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/onet_broken";
  const auto rejects = [&](const std::string& name, auto load, const std::string& file, const std::string& why) {
    const std::string message = error_of([&] { load(OnetModel{"", name, broken + "/" + name}); });
    EXPECT_NE(message.find(broken + "/" + name + "/" + file), std::string::npos) << message;
    EXPECT_NE(message.find(why), std::string::npos) << message;
  };
  rejects("principal_point", load_onet_cameras, "img_choy2016/cameras.npz", "principal point (10, 10)");
  rejects("no_intrinsics", load_onet_cameras, "img_choy2016/cameras.npz", "has world_mat_1 but no camera_mat_1");
  rejects("unpacked_occupancy", load_onet_points, "points.npz", "array 'occupancies' is |b1 [16], expected |u1 [2]");
  rejects("unpacked_occupancy", load_onet_pointcloud, "pointcloud.npz", "<f2 [16, 3] points but <f2 [8, 3] normals");
}

}  // namespace rayonet::data

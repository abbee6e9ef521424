#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/data/prepare.hpp"
#include "core/data/synth.hpp"
#include "core/geometry/inside.hpp"
#include "core/geometry/mesh_io.hpp"
#include "core/geometry/rays.hpp"
#include "core/io/image.hpp"
#include "core/io/safetensors.hpp"
#include "runtime/error.hpp"

namespace rayonet::data {

namespace fs = std::filesystem;

class PrepareTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("rayonet-prepare-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(meshes() / "chair");
    fs::create_directories(meshes() / "torus");
    write_mesh((meshes() / "chair" / "a.obj").string(), synth_mesh("chair", 1));
    write_mesh((meshes() / "torus" / "b.obj").string(), synth_mesh("torus", 2));
    options_.views = 2;
    options_.rays = 64;
    options_.eval_points = 1000;
    options_.seed = 5;
    options_.threads = 2;
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path meshes() const { return root_ / "meshes"; }
  fs::path out() const { return root_ / "out"; }

  fs::path root_;
  PrepareOptions options_;
};

TEST(PackBits, MostSignificantBitFirstAsNumpy) {
  const std::vector<std::uint8_t> bits = {1, 0, 0, 0, 0, 0, 0, 1, 1, 1};
  EXPECT_EQ(pack_bits(bits), (std::vector<std::uint8_t>{0x81, 0xC0}));  // np.packbits gives [129, 192]
  EXPECT_EQ(unpack_bits(pack_bits(bits), bits.size()), bits);
  EXPECT_THROW(unpack_bits({0}, 9), Error);
}

TEST_F(PrepareTest, WritesEveryFileWithOccupanciesThatMatchTheInsideTest) {
  std::vector<ObjectResult> results;
  const PrepareSummary s = prepare_dataset(meshes().string(), out().string(), options_,
                                           [&](const ObjectResult& r, int, int) { results.push_back(r); });
  EXPECT_EQ(s.prepared, 2);
  EXPECT_EQ(s.failed, 0);
  EXPECT_EQ(results.size(), 2u);
  const fs::path obj = out() / "chair" / "a";
  for (const char* f : {"images/00.png", "images/01.png", "cameras.safetensors", "rays.safetensors",
                        "points.safetensors", "surface.safetensors", "meta.json", "done"})
    EXPECT_TRUE(fs::exists(obj / f)) << f;
  for (const char* f : {"train.lst", "val.lst", "test.lst"}) EXPECT_TRUE(fs::exists(out() / "chair" / f)) << f;
  std::ifstream train(out() / "chair" / "train.lst");
  std::string line;
  std::getline(train, line);
  EXPECT_EQ(line, "a");  // with two objects 80/10/10 rounds to all-train

  const Image image = read_image((obj / "images" / "00.png").string());
  EXPECT_EQ(image.width, 137);
  EXPECT_EQ(image.height, 137);

  const TriangleMesh mesh = synth_mesh("chair", 1);  // already normalised, as prepare leaves it
  const InsideTester tester(mesh);
  const TensorFile cams = load_safetensors((obj / "cameras.safetensors").string());
  const TensorFile rays = load_safetensors((obj / "rays.safetensors").string());
  const HostTensor& occ = *rays.find("occupancy");
  ASSERT_EQ(occ.dtype, DType::U8);
  EXPECT_EQ(occ.shape, (Shape{2, 64, 16}));
  const std::vector<std::uint8_t> bits = unpack_bits(occ.bytes, 2 * 64 * 128);
  std::size_t ones = 0;
  for (int v = 0; v < 2; ++v) {
    Camera camera;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        camera.K(i, j) = cams.find("K")->values[static_cast<std::size_t>(9 * v + 3 * i + j)];
        camera.R(i, j) = cams.find("R")->values[static_cast<std::size_t>(9 * v + 3 * i + j)];
      }
      camera.t[i] = cams.find("t")->values[static_cast<std::size_t>(3 * v + i)];
    }
    // The object origin is on the optical axis: it projects to the image centre.
    const Eigen::Vector2d centre = camera.project(camera.to_camera(Eigen::Vector3d::Zero()));
    EXPECT_NEAR(centre.x(), 68.5, 1e-4);
    EXPECT_NEAR(centre.y(), 68.5, 1e-4);
    const float dist = cams.find("viewpoint")->values[static_cast<std::size_t>(3 * v + 2)];
    EXPECT_NEAR(camera.scale(), dist, 1e-5);
    EXPECT_GE(dist, options_.ranges.distance_min);
    EXPECT_LE(dist, options_.ranges.distance_max);

    std::vector<Eigen::Vector2d> uv;
    for (int r = 0; r < 64; ++r)
      uv.emplace_back(rays.find("uv")->values[static_cast<std::size_t>(128 * v + 2 * r)],
                      rays.find("uv")->values[static_cast<std::size_t>(128 * v + 2 * r + 1)]);
    const std::vector<float> xyz = ray_sample_points(camera, uv, {}, Frame::Object);
    const std::vector<std::uint8_t> direct = tester.contains(xyz.data(), xyz.size() / 3);
    // float32 cameras may flip a sample lying on the surface; allow a handful.
    std::size_t differ = 0;
    for (std::size_t k = 0; k < direct.size(); ++k) {
      differ += direct[k] != bits[static_cast<std::size_t>(v) * 64 * 128 + k];
      ones += direct[k];
    }
    EXPECT_LE(differ, 2u) << "view " << v;
  }
  EXPECT_GT(ones, 0u);  // rays that hit the chair see it

  const TensorFile points = load_safetensors((obj / "points.safetensors").string());
  const HostTensor& p = *points.find("points");
  std::vector<Eigen::Vector3f> q;
  for (std::size_t i = 0; i < 1000; ++i) {
    q.emplace_back(p.values[3 * i], p.values[3 * i + 1], p.values[3 * i + 2]);
    EXPECT_LE(q.back().cwiseAbs().maxCoeff(), 0.55f);
  }
  EXPECT_EQ(unpack_bits(points.find("occupancy")->bytes, 1000), tester.contains(q));

  const TensorFile surface = load_safetensors((obj / "surface.safetensors").string());
  EXPECT_EQ(surface.find("points")->shape, (Shape{1000, 3}));
  const std::vector<float>& n = surface.find("normals")->values;
  for (std::size_t i = 0; i < 1000; ++i)
    EXPECT_NEAR(Eigen::Vector3f(n[3 * i], n[3 * i + 1], n[3 * i + 2]).norm(), 1.0f, 1e-5f);

  const nlohmann::json meta = nlohmann::json::parse(std::ifstream(obj / "meta.json"));
  EXPECT_EQ(meta["inside_test"], "ray_parity");
  EXPECT_EQ(meta["views"], 2);
}

TEST_F(PrepareTest, RerunSkipsFinishedObjectsAndBrokenMeshesAreReported) {
  { std::ofstream(meshes() / "torus" / "broken.off") << "OFF\n3 1 0\n0 0 0\nnan 1 0\n0 0 1\n3 0 1 2\n"; }
  { std::ofstream(meshes() / "chair" / "garbage.ply") << "not a mesh"; }
  std::vector<ObjectResult> failed;
  const auto collect = [&](const ObjectResult& r, int, int) {
    if (r.status == ObjectResult::Status::Failed) failed.push_back(r);
  };
  const PrepareSummary first = prepare_dataset(meshes().string(), out().string(), options_, collect);
  EXPECT_EQ(first.prepared, 2);
  EXPECT_EQ(first.failed, 2);
  ASSERT_EQ(failed.size(), 2u);
  for (const ObjectResult& r : failed) {
    EXPECT_TRUE(r.model == "broken" || r.model == "garbage") << r.model;
    EXPECT_NE(r.error.find(r.model), std::string::npos) << r.error;  // the error names the file
    EXPECT_FALSE(fs::exists(out() / r.category / r.model / "done"));
  }

  const auto stamp = fs::last_write_time(out() / "chair" / "a" / "rays.safetensors");
  failed.clear();
  const PrepareSummary second = prepare_dataset(meshes().string(), out().string(), options_, collect);
  EXPECT_EQ(second.prepared, 0);
  EXPECT_EQ(second.skipped, 2);
  EXPECT_EQ(second.failed, 2);  // broken meshes are retried, and fail again
  EXPECT_EQ(fs::last_write_time(out() / "chair" / "a" / "rays.safetensors"), stamp);

  // A folder without the marker (an interrupted run) is redone.
  fs::remove(out() / "torus" / "b" / "done");
  const PrepareSummary third = prepare_dataset(meshes().string(), out().string(), options_);
  EXPECT_EQ(third.prepared, 1);
  EXPECT_TRUE(fs::exists(out() / "torus" / "b" / "done"));
  EXPECT_THROW(prepare_dataset((root_ / "empty").string(), out().string(), options_), Error);
}

TEST_F(PrepareTest, SameSeedSameData) {
  prepare_dataset(meshes().string(), out().string(), options_);
  const TensorFile a = load_safetensors((out() / "torus" / "b" / "rays.safetensors").string());
  options_.threads = 1;
  prepare_dataset(meshes().string(), (root_ / "again").string(), options_);
  const TensorFile b = load_safetensors((root_ / "again" / "torus" / "b" / "rays.safetensors").string());
  EXPECT_EQ(a.find("uv")->values, b.find("uv")->values);
  EXPECT_EQ(a.find("occupancy")->bytes, b.find("occupancy")->bytes);
}

}  // namespace rayonet::data

namespace rayonet::data {

// Synth's appearance files make the renders colourful (several hues, not one grey), and the
// same seed renders the same bytes.
TEST_F(PrepareTest, SynthAppearanceRendersInColourDeterministically) {
  fs::remove_all(meshes());
  SynthOptions synth;
  synth.per_category = 1;
  synth.seed = 11;
  synth.categories = {"cabinet", "vessel"};
  write_synth_dataset(meshes().string(), synth);
  prepare_dataset(meshes().string(), out().string(), options_);
  prepare_dataset(meshes().string(), (root_ / "again").string(), options_);
  // Per image, the hue sectors (60 degrees) holding over 5% of the object's pixels among the
  // clearly coloured ones: a single tint shaded (the plain albedo) fills one in every image;
  // materials fill more (an object of one plain colour can fill one too, so they are counted
  // over all four images).
  long filled = 0;
  for (const char* object : {"cabinet/0000", "vessel/0000"}) {
    SCOPED_TRACE(object);
    std::ifstream meta_file(out() / object / "meta.json");
    EXPECT_TRUE(nlohmann::json::parse(meta_file).value("appearance", false));
    for (const char* view : {"images/00.png", "images/01.png"}) {
      const Image image = read_image((out() / object / view).string());
      std::array<int, 6> sectors{};
      int object_pixels = 0;
      for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
          const float* p = image.pixel(x, y);
          if (p[0] == 1 && p[1] == 1 && p[2] == 1) continue;  // background
          ++object_pixels;
          const float hi = std::max({p[0], p[1], p[2]}), lo = std::min({p[0], p[1], p[2]}), c = hi - lo;
          if (c < 0.1f) continue;
          float hue = hi == p[0] ? (p[1] - p[2]) / c : hi == p[1] ? 2 + (p[2] - p[0]) / c : 4 + (p[0] - p[1]) / c;
          if (hue < 0) hue += 6;
          ++sectors[std::min(5, static_cast<int>(hue))];
        }
      ASSERT_GT(object_pixels, 200);
      filled += std::count_if(sectors.begin(), sectors.end(), [&](int n) { return n > object_pixels / 20; });
      const Image again = read_image((root_ / "again" / object / view).string());
      EXPECT_EQ(image.rgb, again.rgb);
    }
  }
  EXPECT_GT(filled, 4);
  // Without the appearance file the same mesh renders in the one grey-blue albedo: shaded and
  // blended with the white background, every pixel keeps its order red <= green <= blue.
  fs::remove(appearance_path((meshes() / "cabinet" / "0000.obj").string()));
  prepare_dataset(meshes().string(), (root_ / "plain").string(), options_);
  const Image plain = read_image((root_ / "plain" / "cabinet" / "0000" / "images" / "00.png").string());
  for (int y = 0; y < plain.height; ++y)
    for (int x = 0; x < plain.width; ++x) {
      const float* p = plain.pixel(x, y);
      ASSERT_LE(p[0], p[1] + 1.5f / 255) << x << ", " << y;
      ASSERT_LE(p[1], p[2] + 1.5f / 255) << x << ", " << y;
    }
}

}  // namespace rayonet::data

// The public API (include/rayonet/rayonet.hpp) against the library it wraps.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/geometry/mesh_io.hpp"
#include "core/inference/reconstruct.hpp"
#include "core/io/image.hpp"
#include "core/model/checkpoint.hpp"
#include "rayonet/rayonet.hpp"
#include "tests/model/parity_fixture.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace fs = std::filesystem;

class ReconstructorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rayonet-api-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // A tiny-config checkpoint with the parity fixture's weights.
    RayONet net(testing::device(), ModelConfig::tiny());
    testing::load_fixture_state(testing::device(), net.weights());
    save_checkpoint(testing::device(), path("model.safetensors"), net.weights());
    options_.resolution = 9;
    options_.grid_size = 12;
    options_.threshold = 0.5f;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // A width x height image whose values are multiples of 1/255, so a PNG keeps them exactly.
  static Image test_image(int width, int height) {
    Image image(width, height);
    for (std::size_t i = 0; i < image.rgb.size(); ++i) image.rgb[i] = static_cast<float>((i * 37) % 256) / 255.0f;
    return image;
  }

  fs::path dir_;
  ReconstructOptions options_;
};

TEST_F(ReconstructorTest, GivesWhatTheLibraryGives) {
  Reconstructor reconstructor(path("model.safetensors"));
  EXPECT_EQ(reconstructor.image_size(), ModelConfig::tiny().image_size);
  EXPECT_FALSE(reconstructor.device_name().empty());
  const Image image = test_image(64, 64);
  std::int64_t last = 0;
  const ReconstructionResult r = reconstructor.reconstruct(to_planar_rgb(image), 64, 64, options_,
                                                           [&](std::int64_t done, std::int64_t) { last = done; });
  EXPECT_EQ(last, 81);

  RayONet net(testing::device(), ModelConfig::tiny());
  load_checkpoint(testing::device(), path("model.safetensors"), net.weights());
  InferenceNetwork inference(testing::device(), net);
  const Reconstruction want = reconstruct(testing::device(), inference, to_planar_rgb(image), options_);
  EXPECT_EQ(r.resolution, 9);
  EXPECT_EQ(r.samples, net.config().samples);
  EXPECT_EQ(r.depth_min, net.config().depth_min);
  EXPECT_EQ(r.depth_max, net.config().depth_max);
  EXPECT_EQ(r.probabilities, want.probabilities);
  ASSERT_EQ(r.mesh.vertices.size(), want.mesh.vertices.size());
  ASSERT_EQ(r.mesh.faces.size(), want.mesh.faces.size());
  for (std::size_t i = 0; i < r.mesh.vertices.size(); ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(r.mesh.vertices[i][k], want.mesh.vertices[i][k]);
  for (std::size_t i = 0; i < r.mesh.faces.size(); ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(r.mesh.faces[i][k], want.mesh.faces[i][k]);
}

TEST_F(ReconstructorTest, AFileAndItsPixelsGiveTheSameResultAtAnySize) {
  Reconstructor reconstructor(path("model.safetensors"));
  const Image image = test_image(90, 70);
  write_image(path("image.png"), image);
  const ReconstructionResult from_file = reconstructor.reconstruct(path("image.png"), options_);
  const ReconstructionResult from_pixels = reconstructor.reconstruct(to_planar_rgb(image), 90, 70, options_);
  EXPECT_EQ(from_file.probabilities, from_pixels.probabilities);
  EXPECT_EQ(from_file.mesh.faces.size(), from_pixels.mesh.faces.size());
}

TEST_F(ReconstructorTest, ATallPhotoIsPaddedToASquareNotStretched) {
  // 40 x 64 with a grey (0.6) frame around a pattern, and the same by hand centred in a grey
  // 64 x 64 square: the network must see the same input.
  Image tall(40, 64, 0.6f);
  const Image inner = test_image(30, 54);
  for (int y = 0; y < 54; ++y)
    for (int x = 0; x < 30; ++x) std::copy_n(inner.pixel(x, y), 3, tall.pixel(x + 5, y + 5));
  Image square(64, 64, 0.6f);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 40; ++x) std::copy_n(tall.pixel(x, y), 3, square.pixel(x + 12, y));
  write_image(path("tall.png"), tall);
  write_image(path("square.png"), square);
  Reconstructor reconstructor(path("model.safetensors"));
  const ReconstructionResult padded = reconstructor.reconstruct(path("tall.png"), options_);
  const ReconstructionResult by_hand = reconstructor.reconstruct(path("square.png"), options_);
  EXPECT_EQ(padded.probabilities, by_hand.probabilities);
}

TEST_F(ReconstructorTest, AnAlphaChannelIsTheObjectMask) {
  // RGBA: the pattern where alpha is 255, other colours where it is 0; against the pattern
  // on white.
  const Image object = test_image(64, 64);
  cv::Mat bgra(64, 64, CV_8UC4);
  Image on_white(64, 64);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const bool inside = (x - 32) * (x - 32) + (y - 30) * (y - 30) < 400;
      const float* p = object.pixel(x, y);
      const auto byte = [](float v) { return static_cast<unsigned char>(std::lround(v * 255)); };
      bgra.at<cv::Vec4b>(y, x) = inside ? cv::Vec4b(byte(p[2]), byte(p[1]), byte(p[0]), 255)
                                        : cv::Vec4b(40, static_cast<unsigned char>(3 * x), 200, 0);
      if (inside) std::copy_n(p, 3, on_white.pixel(x, y));
    }
  ASSERT_TRUE(cv::imwrite(path("rgba.png"), bgra));
  write_image(path("white.png"), on_white);
  Reconstructor reconstructor(path("model.safetensors"));
  const ReconstructionResult masked = reconstructor.reconstruct(path("rgba.png"), options_);
  const ReconstructionResult white = reconstructor.reconstruct(path("white.png"), options_);
  EXPECT_EQ(masked.probabilities, white.probabilities);
}

TEST_F(ReconstructorTest, WritesTheMeshAndSurvivesAMove) {
  Reconstructor first(path("model.safetensors"));
  Reconstructor reconstructor(std::move(first));
  const ReconstructionResult r = reconstructor.reconstruct(to_planar_rgb(test_image(64, 64)), 64, 64, options_);
  ASSERT_FALSE(r.mesh.empty());
  r.write_mesh(path("mesh.obj"));
  EXPECT_EQ(read_mesh(path("mesh.obj")).faces.size(), r.mesh.faces.size());
  r.write_mesh(path("mesh.glb"));
  EXPECT_GT(fs::file_size(path("mesh.glb")), 12 * r.mesh.faces.size());
}

TEST_F(ReconstructorTest, FailuresAreRuntimeErrors) {
  EXPECT_THROW(Reconstructor{path("missing.safetensors")}, std::runtime_error);
  EXPECT_THROW(Reconstructor(path("model.safetensors"), "no such device"), std::runtime_error);
  Reconstructor reconstructor(path("model.safetensors"));
  EXPECT_THROW(reconstructor.reconstruct(std::vector<float>(10), 64, 64), std::runtime_error);
  EXPECT_THROW(reconstructor.reconstruct(path("missing.png")), std::runtime_error);
  ReconstructOptions bad = options_;
  bad.threshold = 1.5f;
  EXPECT_THROW(reconstructor.reconstruct(to_planar_rgb(test_image(64, 64)), 64, 64, bad), std::runtime_error);
}

}  // namespace rayonet

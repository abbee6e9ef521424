#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <filesystem>

#include "core/geometry/preview.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

// A square pyramid (apex towards -y, up in the image) in front of a SPEC camera: asymmetric
// enough that the views differ.
TriangleMesh pyramid() {
  TriangleMesh m;
  m.vertices = {{-0.3f, 0.2f, 1.7f}, {0.3f, 0.2f, 1.7f}, {0.3f, 0.2f, 2.3f}, {-0.3f, 0.2f, 2.3f}, {0.1f, -0.35f, 2.0f}};
  m.faces = {{0, 1, 2}, {0, 2, 3}, {0, 4, 1}, {1, 4, 2}, {2, 4, 3}, {3, 4, 0}};
  // Orient every face outwards from the centroid.
  const Eigen::Vector3f centre(0.02f, 0.09f, 2.0f);
  for (Eigen::Vector3i& f : m.faces) {
    const Eigen::Vector3f a = m.vertices[f[0]], b = m.vertices[f[1]], c = m.vertices[f[2]];
    if ((b - a).cross(c - a).dot(a - centre) < 0) std::swap(f[1], f[2]);
  }
  return m;
}

}  // namespace

TEST(PreviewTest, TilesTheViewsAndTheFirstIsTheCameraView) {
  const Camera cam = Camera::shapenet(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  PreviewOptions o;
  o.scale = 1;
  const Image tile = render_preview(pyramid(), cam, o);
  ASSERT_EQ(tile.width, 3 * 137);
  ASSERT_EQ(tile.height, 137);
  const Render front = render_mesh(pyramid(), cam, o.render);
  for (int y = 0; y < 137; ++y)
    for (int x = 0; x < 137; ++x)
      for (int c = 0; c < 3; ++c) ASSERT_EQ(tile.pixel(x, y)[c], front.image.pixel(x, y)[c]);
  // The turned views show the object too, but not the same picture.
  for (int v = 1; v < 3; ++v) {
    int drawn = 0, different = 0;
    for (int y = 0; y < 137; ++y)
      for (int x = 0; x < 137; ++x) {
        drawn += tile.pixel(v * 137 + x, y)[0] < 0.99f;
        different += tile.pixel(v * 137 + x, y)[0] != tile.pixel(x, y)[0];
      }
    EXPECT_GT(drawn, 300) << "view " << v;
    EXPECT_GT(different, 50) << "view " << v;
  }
}

TEST(PreviewTest, ScalesTheCameraAndWritesAnImage) {
  const Camera cam = Camera::shapenet(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  PreviewOptions o;
  o.yaw_degrees = {0.0, 45.0};
  const Image tile = render_preview(pyramid(), cam, o);  // scale 2
  EXPECT_EQ(tile.width, 2 * 274);
  EXPECT_EQ(tile.height, 274);
  // Same field of view: the apex projects to twice its pixel coordinates (within a pixel).
  const Eigen::Vector2d apex = cam.project(pyramid().vertices[4].cast<double>()) * 2;
  EXPECT_LT(tile.pixel(static_cast<int>(apex.x()), static_cast<int>(apex.y()) + 2)[0], 0.99f);
  EXPECT_EQ(tile.pixel(static_cast<int>(apex.x()), static_cast<int>(apex.y()) - 2)[0], 1.0f);

  const std::string path =
      (std::filesystem::temp_directory_path() / ("rayonet-preview-" + std::to_string(::getpid()) + ".png")).string();
  write_preview(path, pyramid(), cam, o);
  const Image back = read_image(path);
  std::filesystem::remove(path);
  EXPECT_EQ(back.width, tile.width);
  EXPECT_EQ(back.height, tile.height);

  o.yaw_degrees.clear();
  EXPECT_THROW(render_preview(pyramid(), cam, o), Error);
  o = {};
  o.scale = 0;
  EXPECT_THROW(render_preview(pyramid(), cam, o), Error);
}

}  // namespace rayonet

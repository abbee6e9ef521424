#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "core/geometry/camera.hpp"
#include "core/geometry/rays.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {
const Camera kCamera = Camera::shapenet(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1.5));
}  // namespace

TEST(RaysTest, DirectionsMatchHandComputedValues) {
  ASSERT_DOUBLE_EQ(kCamera.normalized_focal(), 2.1875);
  const Eigen::Vector3d centre = ray_direction(kCamera, 0.5, 0.5);
  EXPECT_EQ(centre, Eigen::Vector3d(0, 0, 1));
  const Eigen::Vector3d corner = ray_direction(kCamera, 0, 1);
  EXPECT_DOUBLE_EQ(corner.x(), -1 / 2.1875);
  EXPECT_DOUBLE_EQ(corner.y(), 1 / 2.1875);
  EXPECT_DOUBLE_EQ(corner.z(), 1);
  const Eigen::Vector3d d = ray_direction(kCamera, 0.75, 0.25);
  EXPECT_DOUBLE_EQ(d.x(), 0.5 / 2.1875);
  EXPECT_DOUBLE_EQ(d.y(), -0.5 / 2.1875);
}

TEST(RaysTest, DirectionsPassThroughTheirPixels) {
  // (u, v) = pixel / width projects back to that pixel: the ray and K agree.
  const Eigen::Vector2d pixel = kCamera.project(5.0 * ray_direction(kCamera, 30.0 / 137, 100.0 / 137));
  EXPECT_NEAR(pixel.x(), 30.0, 1e-9);
  EXPECT_NEAR(pixel.y(), 100.0, 1e-9);
}

TEST(RaysTest, DepthsAreTheSpecLinspace) {
  const std::vector<double> d = sample_depths();
  ASSERT_EQ(d.size(), 128u);
  EXPECT_EQ(d.front(), 0.63);
  EXPECT_EQ(d.back(), 2.16);
  for (std::size_t k = 0; k < d.size(); ++k) EXPECT_NEAR(d[k], 0.63 + (2.16 - 0.63) * static_cast<double>(k) / 127, 1e-12);
  EXPECT_EQ(sample_depths({1.0, 2.0, 1}), std::vector<double>{1.0});
  EXPECT_EQ(sample_depths({1.0, 2.0, 3}), (std::vector<double>{1.0, 1.5, 2.0}));
}

TEST(RaysTest, RejectsBadSampling) {
  EXPECT_THROW(sample_depths({1.0, 2.0, 0}), Error);
  EXPECT_THROW(sample_depths({2.0, 1.0, 4}), Error);
  EXPECT_THROW(sample_depths({0.0, 1.0, 4}), Error);
}

TEST(RaysTest, SamplePointsAreTMx3AtTheirZDepths) {
  const Camera cam = camera_from_viewpoint(30, 20, 1.6);
  const std::vector<Eigen::Vector2d> uv = {{0.5, 0.5}, {0.1, 0.9}};
  const RaySampling s{1.0, 2.0, 3};
  const std::vector<float> p = ray_sample_points(cam, uv, s);
  const std::vector<float> o = ray_sample_points(cam, uv, s, Frame::Object);
  ASSERT_EQ(p.size(), 2u * 3 * 3);
  ASSERT_EQ(o.size(), p.size());
  const double depths[3] = {1.0, 1.5, 2.0};
  for (std::size_t i = 0; i < 2; ++i)
    for (std::size_t k = 0; k < 3; ++k) {
      const std::size_t at = 3 * (i * 3 + k);
      const Eigen::Vector3d expected = depths[k] * ray_direction(cam, uv[i].x(), uv[i].y());
      const Eigen::Vector3d got(p[at], p[at + 1], p[at + 2]);
      EXPECT_LT((got - expected).norm(), 1e-6);
      EXPECT_NEAR(got.z(), depths[k], 1e-6);
      const Eigen::Vector3d in_object(o[at], o[at + 1], o[at + 2]);
      EXPECT_LT((cam.to_camera(in_object) - expected).norm(), 1e-5);
    }
}

TEST(CameraTest, ViewpointCameraLooksAtTheOrigin) {
  for (double az : {0.0, 45.0, 90.0, 200.0, -30.0})
    for (double el : {-60.0, 0.0, 25.0, 80.0}) {
      const Camera cam = camera_from_viewpoint(az, el, 1.7);
      EXPECT_LT((cam.R * cam.R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
      EXPECT_NEAR(cam.R.determinant(), 1, 1e-12);
      EXPECT_LT((cam.to_camera(Eigen::Vector3d::Zero()) - Eigen::Vector3d(0, 0, 1.7)).norm(), 1e-12);
      EXPECT_NEAR(cam.scale(), 1.7, 1e-12);
      const Eigen::Vector2d c = cam.project(cam.to_camera(Eigen::Vector3d::Zero()));
      EXPECT_NEAR(c.x(), 68.5, 1e-9);
      EXPECT_NEAR(c.y(), 68.5, 1e-9);
      // Object up (+y) points up in the image: smaller pixel row.
      EXPECT_LT(cam.project(cam.to_camera(Eigen::Vector3d(0, 0.1, 0))).y(), 68.5);
    }
}

TEST(CameraTest, ViewpointConventionAxes) {
  // Azimuth 0: the camera sits on +z, object +x points right in the image.
  const Camera front = camera_from_viewpoint(0, 0, 2);
  EXPECT_LT((front.to_object(Eigen::Vector3d::Zero()) - Eigen::Vector3d(0, 0, 2)).norm(), 1e-12);
  EXPECT_GT(front.project(front.to_camera(Eigen::Vector3d(0.1, 0, 0))).x(), 68.5);
  // Azimuth 90: on +x; elevation 30: above, at height 2 sin 30.
  const Camera side = camera_from_viewpoint(90, 0, 2);
  EXPECT_LT((side.to_object(Eigen::Vector3d::Zero()) - Eigen::Vector3d(2, 0, 0)).norm(), 1e-12);
  const Camera above = camera_from_viewpoint(0, 30, 2);
  EXPECT_NEAR(above.to_object(Eigen::Vector3d::Zero()).y(), 1.0, 1e-12);
}

TEST(CameraTest, ViewpointRejectsPolesAndBadDistances) {
  EXPECT_THROW(camera_from_viewpoint(0, 90, 1), Error);
  EXPECT_THROW(camera_from_viewpoint(0, -95, 1), Error);
  EXPECT_THROW(camera_from_viewpoint(0, 0, 0), Error);
}

}  // namespace rayonet

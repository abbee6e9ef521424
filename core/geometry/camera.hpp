// The pinhole camera of SPEC.md section 2 (3D-R2N2 renderings): OpenCV axes (x right, y down,
// z forward), intrinsics K in pixels, extrinsics [R|t] taking object (world) coordinates to
// camera coordinates: X_cam = R * X_obj + t.
#pragma once

#include <Eigen/Core>

namespace rayonet {

struct Camera {
  static constexpr int kImageSize = 137;                 // renders are 137 x 137
  static constexpr double kFocalPixels = 149.84375;      // 3D-R2N2 focal length
  static constexpr double kPrincipalPoint = 68.5;        // image centre

  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  int width = kImageSize, height = kImageSize;

  // The SPEC camera with the given extrinsics.
  static Camera shapenet(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);

  // f = 2 * focal / width (2.1875 for the SPEC camera): the ray through p = (u, v) has
  // direction ((2u - 1) / f, (2v - 1) / f, 1).
  double normalized_focal() const { return 2.0 * K(0, 0) / width; }
  // s = |t|, the camera-to-object-origin distance fed to the decoder.
  double scale() const { return t.norm(); }

  Eigen::Vector3d to_camera(const Eigen::Vector3d& object) const { return R * object + t; }
  Eigen::Vector3d to_object(const Eigen::Vector3d& camera) const { return R.transpose() * (camera - t); }
  // Pixel coordinates (x, y) of a camera-frame point with z > 0.
  Eigen::Vector2d project(const Eigen::Vector3d& camera) const;
};

}  // namespace rayonet

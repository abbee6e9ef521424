#include "core/geometry/camera.hpp"

namespace rayonet {

Camera Camera::shapenet(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Camera c;
  c.K << kFocalPixels, 0, kPrincipalPoint, 0, kFocalPixels, kPrincipalPoint, 0, 0, 1;
  c.R = R;
  c.t = t;
  return c;
}

Eigen::Vector2d Camera::project(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d h = K * p;
  return {h.x() / h.z(), h.y() / h.z()};
}

}  // namespace rayonet

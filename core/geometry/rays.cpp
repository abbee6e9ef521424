#include "core/geometry/rays.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "runtime/error.hpp"

namespace rayonet {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

Eigen::Vector3d ray_direction(const Camera& camera, double u, double v) {
  const double f = camera.normalized_focal();
  return {(2 * u - 1) / f, (2 * v - 1) / f, 1.0};
}

std::vector<double> sample_depths(const RaySampling& s) {
  if (s.count < 1 || !(s.d_min > 0) || !(s.d_min <= s.d_max))
    throw Error("sample_depths: need count >= 1 and 0 < d_min <= d_max, got count " + std::to_string(s.count) +
                ", d_min " + std::to_string(s.d_min) + ", d_max " + std::to_string(s.d_max));
  std::vector<double> d(static_cast<std::size_t>(s.count));
  const double step = s.count > 1 ? (s.d_max - s.d_min) / (s.count - 1) : 0.0;
  for (int k = 0; k < s.count; ++k) d[static_cast<std::size_t>(k)] = s.d_min + step * k;
  d.back() = s.count > 1 ? s.d_max : s.d_min;  // exact end point, as numpy.linspace
  return d;
}

std::vector<float> ray_sample_points(const Camera& camera, const std::vector<Eigen::Vector2d>& uv,
                                     const RaySampling& sampling, Frame frame) {
  const std::vector<double> depths = sample_depths(sampling);
  std::vector<float> out(uv.size() * depths.size() * 3);
  float* p = out.data();
  for (const Eigen::Vector2d& q : uv) {
    const Eigen::Vector3d dir = ray_direction(camera, q.x(), q.y());
    for (double d : depths) {
      const Eigen::Vector3d x = frame == Frame::Camera ? Eigen::Vector3d(d * dir) : camera.to_object(d * dir);
      for (int c = 0; c < 3; ++c) *p++ = static_cast<float>(x[c]);
    }
  }
  return out;
}

Camera camera_from_viewpoint(double azimuth_deg, double elevation_deg, double distance) {
  if (!(distance > 0) || !(std::fabs(elevation_deg) < 90))
    throw Error("camera_from_viewpoint: need distance > 0 and |elevation| < 90 degrees, got distance " +
                std::to_string(distance) + ", elevation " + std::to_string(elevation_deg));
  const double az = azimuth_deg * kPi / 180, el = elevation_deg * kPi / 180;
  const Eigen::Vector3d centre =
      distance * Eigen::Vector3d(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az));
  const Eigen::Vector3d forward = -centre.normalized();
  // Image "down" is object -y made orthogonal to the viewing direction.
  const Eigen::Vector3d world_down(0, -1, 0);
  const Eigen::Vector3d down = (world_down - world_down.dot(forward) * forward).normalized();
  const Eigen::Vector3d right = down.cross(forward);
  Eigen::Matrix3d R;
  R.row(0) = right.transpose();
  R.row(1) = down.transpose();
  R.row(2) = forward.transpose();
  return Camera::shapenet(R, -R * centre);
}

}  // namespace rayonet

// Rays of SPEC.md section 2: the ray through a normalised image point p = (u, v) in [0, 1]^2,
// its M samples at evenly spaced camera z-depths, and cameras placed on a viewing sphere
// around the object for rendering views.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/geometry/camera.hpp"

namespace rayonet {

// The M sample depths along every ray: camera z-depths (not distances along the ray) evenly
// spaced in [d_min, d_max], both ends included.
struct RaySampling {
  double d_min = 0.63;
  double d_max = 2.16;
  int count = 128;
};

enum class Frame { Camera, Object };

// ((2u - 1) / f, (2v - 1) / f, 1) with f = camera.normalized_focal(); z is 1, so d * direction
// lies at z-depth d.
Eigen::Vector3d ray_direction(const Camera& camera, double u, double v);

// linspace(d_min, d_max, count); throws Error unless count >= 1 and 0 < d_min <= d_max
// (count 1 gives d_min).
std::vector<double> sample_depths(const RaySampling& sampling = {});

// The sample points X_k = d_k * direction of rays uv[i] = (u, v), as a row-major
// [T, M, 3] array (T = uv.size(), M = sampling.count): point k of ray i starts at
// 3 * (i * M + k). In the camera frame, or mapped to the object frame by camera.to_object.
std::vector<float> ray_sample_points(const Camera& camera, const std::vector<Eigen::Vector2d>& uv,
                                     const RaySampling& sampling = {}, Frame frame = Frame::Camera);

// The SPEC camera on a sphere of radius `distance` around the object origin, looking at it.
// Object frame as in ShapeNet: +y up. The camera centre is
//   distance * (cos(elevation) sin(azimuth), sin(elevation), cos(elevation) cos(azimuth)),
// angles in degrees: azimuth 0, elevation 0 is on the +z axis; azimuth 90 on +x; positive
// elevation looks down from above. Camera axes are OpenCV's: z forward (towards the origin),
// y down (object up projects upwards in the image), x right = y x z. So the origin maps to
// (0, 0, distance) and projects to the image centre, and camera.scale() == distance.
// Throws Error when distance <= 0 or |elevation| >= 90 (the up direction is undefined there).
Camera camera_from_viewpoint(double azimuth_deg, double elevation_deg, double distance);

}  // namespace rayonet

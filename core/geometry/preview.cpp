#include "core/geometry/preview.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "runtime/error.hpp"

namespace rayonet {

namespace {

// The camera whose image is `scale` times larger with the same field of view: pixel edges at
// 0 and width scale with it, so the whole first two rows of K do.
Camera scaled(const Camera& camera, int scale) {
  Camera c = camera;
  c.K.topRows(2) *= scale;
  c.width *= scale;
  c.height *= scale;
  return c;
}

}  // namespace

Image render_preview(const TriangleMesh& mesh, const Camera& camera, const PreviewOptions& options) {
  if (options.yaw_degrees.empty()) throw Error("render_preview: no views requested");
  if (options.scale < 1) throw Error("render_preview: scale " + std::to_string(options.scale) + " must be >= 1");
  const Camera base = scaled(camera, options.scale);

  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  if (!mesh.vertices.empty()) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const Eigen::Vector3f& v : mesh.vertices) {
      lo = lo.cwiseMin(v.cast<double>());
      hi = hi.cwiseMax(v.cast<double>());
    }
    centre = 0.5 * (lo + hi);
  }
  // Turning the object by Q about `centre` is the camera R' = R Q, t' = R (c - Q c) + t, with
  // Q about the camera's y axis (image vertical) expressed in object coordinates.
  const Eigen::Vector3d axis = camera.R.transpose() * Eigen::Vector3d::UnitY();

  const int n = static_cast<int>(options.yaw_degrees.size());
  Image tile(n * base.width, base.height);
  for (int v = 0; v < n; ++v) {
    const Eigen::Matrix3d Q = Eigen::AngleAxisd(options.yaw_degrees[v] * M_PI / 180.0, axis).toRotationMatrix();
    Camera view = base;
    view.R = camera.R * Q;
    view.t = camera.R * (centre - Q * centre) + camera.t;
    const Render r = render_mesh(mesh, view, options.render);
    for (int y = 0; y < base.height; ++y)
      std::copy(r.image.pixel(0, y), r.image.pixel(0, y) + 3 * base.width, tile.pixel(v * base.width, y));
  }
  return tile;
}

void write_preview(const std::string& path, const TriangleMesh& mesh, const Camera& camera,
                   const PreviewOptions& options) {
  write_image(path, render_preview(mesh, camera, options));
}

}  // namespace rayonet

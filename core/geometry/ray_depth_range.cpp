#include "core/geometry/ray_depth_range.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "runtime/error.hpp"

namespace rayonet {

RayDepthRanges ray_depth_ranges(const TriangleMesh& mesh, const Camera& camera, int S) {
  if (S < 2) throw Error("ray_depth_ranges: S = " + std::to_string(S) + ", need at least 2 rays per side");
  RayDepthRanges out;
  out.S = S;
  const std::size_t rays = static_cast<std::size_t>(S) * static_cast<std::size_t>(S);
  out.near.assign(rays, std::numeric_limits<float>::infinity());
  out.far.assign(rays, -std::numeric_limits<float>::infinity());
  const double f = camera.normalized_focal(), step = S - 1;
  const int n = static_cast<int>(mesh.vertices.size());
  for (std::size_t face = 0; face < mesh.faces.size(); ++face) {
    // Each vertex as (grid u, grid v, 1 / z): ray (u, v) has direction ((2u / step - 1) / f, ...),
    // so a camera point (x, y, z) lies on the ray of grid position ((x / z * f + 1) / 2 * step, ...).
    double gu[3], gv[3], inv_z[3];
    for (int k = 0; k < 3; ++k) {
      const int i = mesh.faces[face][k];
      if (i < 0 || i >= n)
        throw Error("ray_depth_ranges: face " + std::to_string(face) + " indexes vertex " + std::to_string(i) + " of " +
                    std::to_string(n));
      const Eigen::Vector3d p = camera.to_camera(mesh.vertices[static_cast<std::size_t>(i)].cast<double>());
      if (!(p.z() > 0))
        throw Error("ray_depth_ranges: face " + std::to_string(face) + " reaches behind the camera (z = " +
                    std::to_string(p.z()) + ")");
      gu[k] = (p.x() / p.z() * f + 1) / 2 * step;
      gv[k] = (p.y() / p.z() * f + 1) / 2 * step;
      inv_z[k] = 1 / p.z();
    }
    const double area = (gu[1] - gu[0]) * (gv[2] - gv[0]) - (gu[2] - gu[0]) * (gv[1] - gv[0]);
    if (!(std::abs(area) > 0)) continue;  // edge-on: the neighbouring faces give its depths
    // Clamped before converting: a vertex close to the camera plane projects very far out.
    const auto first = [S](double lo) { return static_cast<int>(std::ceil(std::clamp(lo, 0.0, S - 1.0))); };
    const auto last = [S](double hi) { return static_cast<int>(std::floor(std::clamp(hi, 0.0, S - 1.0))); };
    const int u0 = first(std::min({gu[0], gu[1], gu[2]})), u1 = last(std::max({gu[0], gu[1], gu[2]}));
    const int v0 = first(std::min({gv[0], gv[1], gv[2]})), v1 = last(std::max({gv[0], gv[1], gv[2]}));
    if (std::max({gu[0], gu[1], gu[2]}) < 0 || std::min({gu[0], gu[1], gu[2]}) > S - 1 ||
        std::max({gv[0], gv[1], gv[2]}) < 0 || std::min({gv[0], gv[1], gv[2]}) > S - 1)
      continue;  // wholly beside the ray grid
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        // Barycentric weights; all of one sign (or zero, on an edge) inside.
        double w[3];
        for (int k = 0; k < 3; ++k) {
          const int a = (k + 1) % 3, b = (k + 2) % 3;
          w[k] = ((gu[b] - gu[a]) * (v - gv[a]) - (gv[b] - gv[a]) * (u - gu[a])) / area;
        }
        if (w[0] < 0 || w[1] < 0 || w[2] < 0) continue;
        const float z = static_cast<float>(1 / (w[0] * inv_z[0] + w[1] * inv_z[1] + w[2] * inv_z[2]));
        const std::size_t ray = static_cast<std::size_t>(v) * static_cast<std::size_t>(S) + static_cast<std::size_t>(u);
        out.near[ray] = std::min(out.near[ray], z);
        out.far[ray] = std::max(out.far[ray], z);
      }
  }
  return out;
}

}  // namespace rayonet

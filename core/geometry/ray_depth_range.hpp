// The nearest and farthest surface depth of a mesh along each ray of the S x S grid that
// reconstruct queries (SPEC.md section 3; core/geometry/frustum.hpp gives the ray layout): what
// an oracle knows that a single image does not, for the extrusion baseline of `rayonet eval`.
#pragma once

#include <vector>

#include "core/geometry/camera.hpp"
#include "core/geometry/mesh.hpp"

namespace rayonet {

struct RayDepthRanges {
  int S = 0;
  // Per ray v * S + u: camera z-depths of the nearest and farthest crossing of the surface;
  // +inf and -inf for a ray that misses the mesh.
  std::vector<float> near, far;

  bool hit(int ray) const { return near[static_cast<std::size_t>(ray)] <= far[static_cast<std::size_t>(ray)]; }
};

// Ray (u, v) passes through image point (u / (S - 1), v / (S - 1)) of `camera`. A ray through an
// edge or vertex counts as crossing it. Error when S < 2 or a face indexes no vertex or has a
// vertex at or behind the camera plane (z <= 0).
RayDepthRanges ray_depth_ranges(const TriangleMesh& object_mesh, const Camera& camera, int S);

}  // namespace rayonet

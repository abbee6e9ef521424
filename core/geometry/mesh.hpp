// A triangle mesh on the host: what mesh I/O reads and writes, marching cubes produces, the
// rasteriser draws and the inside test queries. Faces index vertices counter-clockwise seen
// from outside (outward normals by the right-hand rule).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace rayonet {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> faces;

  bool empty() const { return faces.empty(); }
};

}  // namespace rayonet

// Inside/outside tests of points against a triangle mesh (SPEC.md sections 2 and 4), over a
// bounding volume hierarchy of the triangles, multithreaded over the queries.
//  - Ray parity (the reference's test, needs a watertight mesh): a point is inside only when
//    both the ray along +z and the ray along -z cross the surface an odd number of times.
//    Exact-sign predicates and a top-left tie rule count a ray through a shared edge or vertex
//    exactly once.
//  - Generalised winding number w (Jacobson et al. 2013), for meshes with holes or
//    self-intersections: the sum of the triangles' signed solid angles over 4 pi; inside when
//    w > 0.5. Exact solid angles near the query; a BVH node farther than kFarFactor times its
//    radius counts as one dipole (its area-weighted normal at its area-weighted centroid,
//    Barill et al. 2018's first-order term).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/geometry/mesh.hpp"

namespace rayonet {

// Every edge is shared by exactly two faces that traverse it in opposite directions
// (consistent orientation). Vertices at the same position count as one.
bool is_watertight(const TriangleMesh& mesh);

enum class InsideMethod {
  Automatic,      // ray parity for a watertight mesh, the winding number otherwise
  RayParity,
  WindingNumber,
};

class InsideTester {
 public:
  // How far (in node radii) a BVH node must be for its dipole to replace its triangles.
  static constexpr double kFarFactor = 2.5;

  // Builds the BVH; the mesh is copied. Throws Error for an index out of range.
  explicit InsideTester(const TriangleMesh& mesh);

  bool watertight() const { return watertight_; }
  // Parity for Automatic, or the method itself.
  InsideMethod resolve(InsideMethod method) const;

  // 1 inside, 0 outside, for points[i]; threads <= 0 uses std::thread::hardware_concurrency.
  std::vector<std::uint8_t> contains(const std::vector<Eigen::Vector3f>& points,
                                     InsideMethod method = InsideMethod::Automatic, int threads = 0) const;
  // The same for n points stored as x, y, z triples (e.g. ray_sample_points' [T, M, 3]).
  std::vector<std::uint8_t> contains(const float* xyz, std::size_t n, InsideMethod method = InsideMethod::Automatic,
                                     int threads = 0) const;

  double winding_number(const Eigen::Vector3d& q) const;
  bool parity_inside(const Eigen::Vector3d& q) const;

 private:
  struct Node {
    Eigen::Vector3d lo, hi;      // bounding box of the triangles
    Eigen::Vector3d centroid;    // area-weighted centroid
    Eigen::Vector3d normal;      // sum of area-weighted normals, 0.5 * (b - a) x (c - a)
    double radius = 0;           // farthest vertex from centroid
    int first = 0, count = 0;    // leaf: triangles [first, first + count) of tri_
    int left = -1, right = -1;   // inner node: children
  };
  struct Triangle {
    Eigen::Vector3d a, b, c;
  };

  // Makes the node for triangles order[first, first + count) and, recursively, its children;
  // returns its index.
  int build(int first, int count, const std::vector<Eigen::Vector3d>& centres, std::vector<int>& order);

  std::vector<Triangle> tri_;  // in BVH leaf order
  std::vector<Node> nodes_;    // nodes_[0] is the root
  bool watertight_ = false;
};

}  // namespace rayonet

// Topology and volume checks on triangle meshes, shared by the meshing tests.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include "core/geometry/mesh.hpp"

namespace rayonet::testing {

// Signed volume: positive when faces are counter-clockwise seen from outside.
inline double signed_volume(const TriangleMesh& mesh) {
  double v = 0;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d a = mesh.vertices[f[0]].cast<double>(), b = mesh.vertices[f[1]].cast<double>(),
                          c = mesh.vertices[f[2]].cast<double>();
    v += a.dot(b.cross(c)) / 6.0;
  }
  return v;
}

// Passes when every vertex is used, no face repeats a vertex, every directed edge occurs once
// and its reverse once (watertight, each edge in exactly two faces, consistently oriented), and
// the faces around every vertex form a single fan (vertex manifold).
inline ::testing::AssertionResult closed_oriented_manifold(const TriangleMesh& mesh) {
  std::map<std::pair<int, int>, int> directed;
  std::vector<std::map<int, int>> link(mesh.vertices.size());  // at vertex a: b -> c per face (a, b, c)
  for (const Eigen::Vector3i& f : mesh.faces) {
    for (int m = 0; m < 3; ++m) {
      const int a = f[m], b = f[(m + 1) % 3], c = f[(m + 2) % 3];
      if (a < 0 || a >= static_cast<int>(mesh.vertices.size()))
        return ::testing::AssertionFailure() << "vertex index " << a << " out of range";
      if (a == b) return ::testing::AssertionFailure() << "degenerate face with vertex " << a;
      if (++directed[{a, b}] > 1) return ::testing::AssertionFailure() << "directed edge " << a << "->" << b << " twice";
      link[a][b] = c;
    }
  }
  for (const auto& [edge, count] : directed)
    if (!directed.count({edge.second, edge.first}))
      return ::testing::AssertionFailure() << "edge " << edge.first << "-" << edge.second << " has one face";
  for (std::size_t a = 0; a < link.size(); ++a) {
    if (link[a].empty()) return ::testing::AssertionFailure() << "vertex " << a << " unused";
    std::size_t steps = 0;
    const int start = link[a].begin()->first;
    int b = start;
    do {
      b = link[a].at(b);
      ++steps;
    } while (b != start && steps <= link[a].size());
    if (steps != link[a].size())
      return ::testing::AssertionFailure() << "vertex " << a << ": faces form more than one fan";
  }
  return ::testing::AssertionSuccess();
}

inline long euler_characteristic(const TriangleMesh& mesh) {
  std::set<std::pair<int, int>> edges;
  for (const Eigen::Vector3i& f : mesh.faces)
    for (int m = 0; m < 3; ++m) edges.insert(std::minmax(f[m], f[(m + 1) % 3]));
  return static_cast<long>(mesh.vertices.size()) - static_cast<long>(edges.size()) + static_cast<long>(mesh.faces.size());
}

}  // namespace rayonet::testing

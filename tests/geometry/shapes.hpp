// Analytic test shapes as triangle meshes, counter-clockwise seen from outside.
#pragma once

#include <Eigen/Geometry>
#include <cmath>

#include "core/geometry/icosphere.hpp"
#include "core/geometry/mesh.hpp"

namespace rayonet::testing {

// The cube [-h, h]^3: 8 vertices, 12 triangles (each square split along a diagonal).
inline TriangleMesh make_cube(float h = 0.5f) {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1 ? h : -h, i & 2 ? h : -h, i & 4 ? h : -h);
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.emplace_back(q[0], q[1], q[2]);
    m.faces.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

// An icosahedron subdivided `levels` times on the sphere of `radius`: 20 * 4^levels
// triangles (5120 at level 4, 20480 at level 5).
inline TriangleMesh make_icosphere(int levels, float radius = 0.5f) { return icosphere(levels, radius); }

// A torus around the y axis: ring radius R, tube radius r, n x n quads split in two.
inline TriangleMesh make_torus(float R, float r, int n) {
  TriangleMesh m;
  const float two_pi = 6.28318530717958647692f;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const float u = two_pi * static_cast<float>(i) / static_cast<float>(n);
      const float w = two_pi * static_cast<float>(j) / static_cast<float>(n);
      m.vertices.emplace_back((R + r * std::cos(w)) * std::cos(u), r * std::sin(w), (R + r * std::cos(w)) * std::sin(u));
    }
  auto id = [n](int i, int j) { return ((i + n) % n) * n + (j + n) % n; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      m.faces.emplace_back(id(i, j), id(i, j + 1), id(i + 1, j + 1));
      m.faces.emplace_back(id(i, j), id(i + 1, j + 1), id(i + 1, j));
    }
  return m;
}

}  // namespace rayonet::testing

// Analytic test shapes as triangle meshes, counter-clockwise seen from outside.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <utility>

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

// An icosahedron subdivided `levels` times with vertices pushed onto the sphere of `radius`:
// 20 * 4^levels triangles (5120 at level 4, 20480 at level 5).
inline TriangleMesh make_icosphere(int levels, float radius = 0.5f) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2;
  TriangleMesh m;
  m.vertices = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  m.faces = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (Eigen::Vector3f& v : m.vertices) v.normalize();
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      m.vertices.push_back((m.vertices[static_cast<std::size_t>(a)] + m.vertices[static_cast<std::size_t>(b)]).normalized());
      return midpoint[key] = static_cast<int>(m.vertices.size()) - 1;
    };
    std::vector<Eigen::Vector3i> faces;
    for (const Eigen::Vector3i& f : m.faces) {
      const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
      faces.insert(faces.end(), {{f[0], ab, ca}, {f[1], bc, ab}, {f[2], ca, bc}, {ab, bc, ca}});
    }
    m.faces = std::move(faces);
  }
  for (Eigen::Vector3f& v : m.vertices) v *= radius;
  return m;
}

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

#include "core/geometry/icosphere.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <utility>

namespace rayonet {

TriangleMesh icosphere(int levels, float radius) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2;
  TriangleMesh m;
  m.vertices = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  m.faces = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (Eigen::Vector3f& v : m.vertices) v.normalize();
  for (int level = 0; level < levels; ++level) {
    // One new vertex per edge, shared by the two faces beside it.
    std::map<std::pair<int, int>, int> midpoint;
    const auto mid = [&](int a, int b) {
      const auto [it, added] = midpoint.try_emplace(std::minmax(a, b), static_cast<int>(m.vertices.size()));
      if (added)
        m.vertices.push_back(
            (m.vertices[static_cast<std::size_t>(a)] + m.vertices[static_cast<std::size_t>(b)]).normalized());
      return it->second;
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

}  // namespace rayonet

#include "core/geometry/surface_sample.hpp"

#include <Eigen/Geometry>
#include <algorithm>

#include "core/data/random.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

struct Corners {
  Eigen::Vector3d a, b, c;
};

Corners corners(const TriangleMesh& m, const Eigen::Vector3i& t) {
  return {m.vertices[static_cast<std::size_t>(t[0])].cast<double>(),
          m.vertices[static_cast<std::size_t>(t[1])].cast<double>(),
          m.vertices[static_cast<std::size_t>(t[2])].cast<double>()};
}

double area(const Corners& t) { return 0.5 * (t.b - t.a).cross(t.c - t.a).norm(); }

void append(std::vector<float>& out, const Eigen::Vector3d& v) {
  for (int c = 0; c < 3; ++c) out.push_back(static_cast<float>(v[c]));
}

}  // namespace

double surface_area(const TriangleMesh& mesh) {
  double total = 0;
  for (const Eigen::Vector3i& t : mesh.faces) total += area(corners(mesh, t));
  return total;
}

SurfaceSamples sample_surface(const TriangleMesh& m, int n, std::mt19937_64& rng) {
  std::vector<int> faces;          // faces of positive area
  std::vector<double> cumulative;  // running sum of their areas
  double total = 0;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const double a = area(corners(m, m.faces[f]));
    if (!(a > 0)) continue;
    total += a;
    faces.push_back(static_cast<int>(f));
    cumulative.push_back(total);
  }
  if (faces.empty()) throw Error("the mesh has no face of positive area to sample");
  SurfaceSamples s;
  s.points.reserve(3 * static_cast<std::size_t>(std::max(n, 0)));
  s.normals.reserve(s.points.capacity());
  for (int i = 0; i < n; ++i) {
    const std::size_t k = std::min<std::size_t>(
        static_cast<std::size_t>(std::upper_bound(cumulative.begin(), cumulative.end(), data::uniform01(rng) * total) -
                                 cumulative.begin()),
        faces.size() - 1);
    const Corners t = corners(m, m.faces[static_cast<std::size_t>(faces[k])]);
    const double r = std::sqrt(data::uniform01(rng)), w = data::uniform01(rng);  // uniform barycentrics
    append(s.points, (1 - r) * t.a + r * (1 - w) * t.b + r * w * t.c);
    append(s.normals, (t.b - t.a).cross(t.c - t.a).normalized());
  }
  return s;
}

}  // namespace rayonet

#include "core/data/synth.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "core/data/random.hpp"
#include "core/geometry/icosphere.hpp"
#include "core/geometry/mesh_io.hpp"
#include "runtime/error.hpp"

namespace rayonet::data {

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Box {
  Eigen::Vector3d lo, hi;
};

// A uniformly random rotation (Shoemake's unit quaternion from three uniforms).
Eigen::Matrix3d random_rotation(std::mt19937_64& rng) {
  const double u1 = uniform01(rng), u2 = uniform01(rng), u3 = uniform01(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(a * std::sin(2 * kPi * u2), a * std::cos(2 * kPi * u2), b * std::sin(2 * kPi * u3),
                             b * std::cos(2 * kPi * u3));
  return q.normalized().toRotationMatrix();
}

void transform(TriangleMesh& m, const Eigen::Matrix3d& R) {
  for (Eigen::Vector3f& v : m.vertices) v = (R * v.cast<double>()).cast<float>();
}

// The boundary of the union of axis-aligned boxes. The grid of every box's planes splits
// space into cells that are wholly inside or outside; each face between an inside and an
// outside cell becomes two triangles on shared grid vertices, so the surface is closed and
// oriented. (Parts meeting only along an edge would make it non-manifold; the designs below
// avoid that.)
TriangleMesh union_of_boxes(const std::vector<Box>& boxes) {
  std::vector<double> axis[3];
  for (const Box& b : boxes)
    for (int a = 0; a < 3; ++a) axis[a].insert(axis[a].end(), {b.lo[a], b.hi[a]});
  for (auto& c : axis) {
    std::sort(c.begin(), c.end());
    c.erase(std::unique(c.begin(), c.end()), c.end());
  }
  const int n[3] = {static_cast<int>(axis[0].size()) - 1, static_cast<int>(axis[1].size()) - 1,
                    static_cast<int>(axis[2].size()) - 1};
  const auto inside = [&](Eigen::Vector3i c) {
    for (int a = 0; a < 3; ++a)
      if (c[a] < 0 || c[a] >= n[a]) return false;
    const Eigen::Vector3d centre(0.5 * (axis[0][c[0]] + axis[0][c[0] + 1]), 0.5 * (axis[1][c[1]] + axis[1][c[1] + 1]),
                                 0.5 * (axis[2][c[2]] + axis[2][c[2] + 1]));
    for (const Box& b : boxes)
      if ((centre.array() > b.lo.array()).all() && (centre.array() < b.hi.array()).all()) return true;
    return false;
  };
  TriangleMesh m;
  std::map<std::array<int, 3>, int> ids;  // grid point -> vertex, made on first use
  const auto vertex = [&](Eigen::Vector3i g) {
    const auto [it, added] = ids.try_emplace({g[0], g[1], g[2]}, static_cast<int>(m.vertices.size()));
    if (added) m.vertices.emplace_back(axis[0][g[0]], axis[1][g[1]], axis[2][g[2]]);
    return it->second;
  };
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int k = 0; k < n[2]; ++k) {
        const Eigen::Vector3i cell(i, j, k);
        if (!inside(cell)) continue;
        for (int a = 0; a < 3; ++a)
          for (int side = 0; side < 2; ++side) {
            Eigen::Vector3i next = cell;
            next[a] += side ? 1 : -1;
            if (inside(next)) continue;
            // Corners in the plane of axes b, c (cyclic after a): this order is CCW seen from
            // +a (e_b x e_c = e_a), reversed for the face towards -a.
            const int b = (a + 1) % 3, c = (a + 2) % 3;
            Eigen::Vector3i q[4];
            for (int corner = 0; corner < 4; ++corner) {
              q[corner] = cell;
              q[corner][a] += side;
              q[corner][b] += corner == 1 || corner == 2;
              q[corner][c] += corner >= 2;
            }
            if (!side) std::swap(q[1], q[3]);
            const int v0 = vertex(q[0]), v1 = vertex(q[1]), v2 = vertex(q[2]), v3 = vertex(q[3]);
            m.faces.emplace_back(v0, v1, v2);
            m.faces.emplace_back(v0, v2, v3);
          }
      }
  return m;
}

Box box(double x0, double x1, double y0, double y1, double z0, double z1) { return {{x0, y0, z0}, {x1, y1, z1}}; }

// Four legs of side `leg` under a top of half extents (hx, hz), `inset` from its edges.
void add_legs(std::vector<Box>& parts, double hx, double hz, double inset, double leg, double height) {
  for (double sx : {-1.0, 1.0})
    for (double sz : {-1.0, 1.0}) {
      const double x = sx * (hx - inset), z = sz * (hz - inset);  // the leg's outer corner
      parts.push_back(box(std::min(x, x - sx * leg), std::max(x, x - sx * leg), 0, height, std::min(z, z - sz * leg),
                          std::max(z, z - sz * leg)));
    }
}

TriangleMesh make_box(std::mt19937_64& rng) {
  const double hx = uniform(rng, 0.15, 0.5), hy = uniform(rng, 0.15, 0.5), hz = uniform(rng, 0.15, 0.5);
  TriangleMesh m = union_of_boxes({box(-hx, hx, -hy, hy, -hz, hz)});
  transform(m, Eigen::AngleAxisd(uniform(rng, 0, 2 * kPi), Eigen::Vector3d::UnitY()).toRotationMatrix());
  return m;
}

TriangleMesh make_chair(std::mt19937_64& rng) {
  const double hx = uniform(rng, 0.2, 0.3), hz = uniform(rng, 0.2, 0.3), height = uniform(rng, 0.35, 0.5);
  const double seat = uniform(rng, 0.04, 0.08), leg = uniform(rng, 0.04, 0.08), back = uniform(rng, 0.04, 0.08);
  const double back_height = uniform(rng, 0.3, 0.6);
  std::vector<Box> parts = {box(-hx, hx, height, height + seat, -hz, hz),
                            box(-hx, hx, height + seat, height + seat + back_height, -hz, -hz + back)};
  add_legs(parts, hx, hz, 0, leg, height);
  return union_of_boxes(parts);
}

TriangleMesh make_table(std::mt19937_64& rng) {
  const double hx = uniform(rng, 0.4, 0.7), hz = uniform(rng, 0.25, 0.45), height = uniform(rng, 0.5, 0.8);
  const double top = uniform(rng, 0.03, 0.07), leg = uniform(rng, 0.04, 0.1), inset = uniform(rng, 0, 0.1);
  std::vector<Box> parts = {box(-hx, hx, height, height + top, -hz, hz)};
  add_legs(parts, hx, hz, inset, leg, height);
  return union_of_boxes(parts);
}

TriangleMesh make_ellipsoid(std::mt19937_64& rng) {
  TriangleMesh m = icosphere(3);  // 1280 triangles on the unit sphere
  const Eigen::Vector3f axes(static_cast<float>(uniform(rng, 0.3, 1)), static_cast<float>(uniform(rng, 0.3, 1)),
                             static_cast<float>(uniform(rng, 0.3, 1)));
  for (Eigen::Vector3f& v : m.vertices) v = v.cwiseProduct(axes);
  transform(m, random_rotation(rng));
  return m;
}

TriangleMesh make_cylinder(std::mt19937_64& rng) {
  constexpr int kSides = 48;
  const double r = uniform(rng, 0.2, 0.5), h = uniform(rng, 0.3, 1.2);
  TriangleMesh m;
  for (int i = 0; i < kSides; ++i) {
    const double a = 2 * kPi * i / kSides;
    m.vertices.emplace_back(r * std::cos(a), -h / 2, -r * std::sin(a));  // bottom ring, CCW seen from +y
    m.vertices.emplace_back(r * std::cos(a), h / 2, -r * std::sin(a));   // top ring
  }
  const int bottom = 2 * kSides, top = bottom + 1;
  m.vertices.emplace_back(0, -h / 2, 0);
  m.vertices.emplace_back(0, h / 2, 0);
  for (int i = 0; i < kSides; ++i) {
    const int b0 = 2 * i, t0 = b0 + 1, b1 = 2 * ((i + 1) % kSides), t1 = b1 + 1;
    m.faces.emplace_back(b0, b1, t1);
    m.faces.emplace_back(b0, t1, t0);
    m.faces.emplace_back(top, t0, t1);
    m.faces.emplace_back(bottom, b1, b0);
  }
  transform(m, random_rotation(rng));
  return m;
}

TriangleMesh make_torus(std::mt19937_64& rng) {
  constexpr int kRing = 48, kTube = 24;
  const double R = uniform(rng, 0.3, 0.5), r = R * uniform(rng, 0.15, 0.6);
  TriangleMesh m;
  for (int i = 0; i < kRing; ++i)
    for (int j = 0; j < kTube; ++j) {
      const double u = 2 * kPi * i / kRing, w = 2 * kPi * j / kTube;
      m.vertices.emplace_back((R + r * std::cos(w)) * std::cos(u), r * std::sin(w), (R + r * std::cos(w)) * std::sin(u));
    }
  const auto id = [](int i, int j) { return (i % kRing) * kTube + j % kTube; };
  for (int i = 0; i < kRing; ++i)
    for (int j = 0; j < kTube; ++j) {
      m.faces.emplace_back(id(i, j), id(i, j + 1), id(i + 1, j + 1));
      m.faces.emplace_back(id(i, j), id(i + 1, j + 1), id(i + 1, j));
    }
  transform(m, random_rotation(rng));
  return m;
}

}  // namespace

const std::vector<std::string>& synth_categories() {
  static const std::vector<std::string> names = {"box", "ellipsoid", "cylinder", "torus", "chair", "table"};
  return names;
}

TriangleMesh synth_mesh(const std::string& category, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  TriangleMesh m;
  if (category == "box") m = make_box(rng);
  else if (category == "ellipsoid") m = make_ellipsoid(rng);
  else if (category == "cylinder") m = make_cylinder(rng);
  else if (category == "torus") m = make_torus(rng);
  else if (category == "chair") m = make_chair(rng);
  else if (category == "table") m = make_table(rng);
  else throw Error("synth: unknown category '" + category + "'");
  normalize_mesh(m);
  return m;
}

std::vector<std::string> write_synth_dataset(const std::string& out_dir, const SynthOptions& options) {
  if (options.per_category < 1)
    throw Error("synth: need at least one object per category, got " + std::to_string(options.per_category));
  const std::vector<std::string>& categories = options.categories.empty() ? synth_categories() : options.categories;
  for (const std::string& c : categories)
    if (std::find(synth_categories().begin(), synth_categories().end(), c) == synth_categories().end())
      throw Error("synth: unknown category '" + c + "'");
  std::vector<std::string> written;
  for (const std::string& category : categories) {
    const std::filesystem::path dir = std::filesystem::path(out_dir) / category;
    std::filesystem::create_directories(dir);
    for (int i = 0; i < options.per_category; ++i) {
      char id[16];
      std::snprintf(id, sizeof id, "%04d", i);
      const std::string path = (dir / (std::string(id) + ".obj")).string();
      write_mesh(path, synth_mesh(category, derive_seed(options.seed, category + "/" + id)));
      written.push_back(path);
    }
  }
  return written;
}

}  // namespace rayonet::data

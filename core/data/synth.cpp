#include "core/data/synth.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>

#include "core/data/appearance.hpp"
#include "core/data/random.hpp"
#include "core/geometry/grid.hpp"
#include "core/geometry/icosphere.hpp"
#include "core/geometry/marching_cubes.hpp"
#include "core/geometry/mesh_io.hpp"
#include "runtime/error.hpp"

namespace rayonet::data {

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Box {
  Eigen::Vector3d lo, hi;
};

// A design's surface and, per face, the part it bounds (for the per-part materials).
struct Shape {
  TriangleMesh mesh;
  std::vector<int> face_part;
  int parts = 1;
};

Shape one_part(TriangleMesh mesh) {
  const std::size_t faces = mesh.faces.size();
  return {std::move(mesh), std::vector<int>(faces, 0), 1};
}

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
// avoid that.) A face belongs to the first box that holds its inside cell.
Shape union_of_boxes(const std::vector<Box>& boxes) {
  std::vector<double> axis[3];
  for (const Box& b : boxes)
    for (int a = 0; a < 3; ++a) axis[a].insert(axis[a].end(), {b.lo[a], b.hi[a]});
  for (auto& c : axis) {
    // Planes that differ only by rounding (parts computed to meet) are one plane: as floats
    // they would weld into collapsed faces.
    std::sort(c.begin(), c.end());
    c.erase(std::unique(c.begin(), c.end(), [](double a, double b) { return b - a < 1e-9; }), c.end());
  }
  const int n[3] = {static_cast<int>(axis[0].size()) - 1, static_cast<int>(axis[1].size()) - 1,
                    static_cast<int>(axis[2].size()) - 1};
  const auto owner = [&](Eigen::Vector3i c) {  // the first box holding cell c, -1 for none
    for (int a = 0; a < 3; ++a)
      if (c[a] < 0 || c[a] >= n[a]) return -1;
    const Eigen::Vector3d centre(0.5 * (axis[0][c[0]] + axis[0][c[0] + 1]), 0.5 * (axis[1][c[1]] + axis[1][c[1] + 1]),
                                 0.5 * (axis[2][c[2]] + axis[2][c[2] + 1]));
    for (std::size_t b = 0; b < boxes.size(); ++b)
      if ((centre.array() > boxes[b].lo.array()).all() && (centre.array() < boxes[b].hi.array()).all())
        return static_cast<int>(b);
    return -1;
  };
  Shape shape;
  shape.parts = static_cast<int>(boxes.size());
  TriangleMesh& m = shape.mesh;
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
        const int part = owner(cell);
        if (part < 0) continue;
        for (int a = 0; a < 3; ++a)
          for (int side = 0; side < 2; ++side) {
            Eigen::Vector3i next = cell;
            next[a] += side ? 1 : -1;
            if (owner(next) >= 0) continue;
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
            shape.face_part.insert(shape.face_part.end(), {part, part});
          }
      }
  return shape;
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

Shape make_box(std::mt19937_64& rng) {
  const double hx = uniform(rng, 0.15, 0.5), hy = uniform(rng, 0.15, 0.5), hz = uniform(rng, 0.15, 0.5);
  Shape s = union_of_boxes({box(-hx, hx, -hy, hy, -hz, hz)});
  transform(s.mesh, Eigen::AngleAxisd(uniform(rng, 0, 2 * kPi), Eigen::Vector3d::UnitY()).toRotationMatrix());
  return s;
}

// --- Signed distance fields -----------------------------------------------------------------
// A rounded design is a union of primitive solids, each a signed distance function (negative
// inside; exact or a close bound near its surface) with a bounding box. The union (the minimum
// of the parts) is sampled on a regular grid and extracted by marching cubes.

using Vec2 = Eigen::Vector2f;
using Vec3 = Eigen::Vector3f;

struct Part {
  Eigen::AlignedBox3f bounds;  // contains the solid
  std::function<float(const Vec3&)> sdf;
};

Vec3 v3(double x, double y, double z) {
  return Vec3(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
}

// Axis-aligned box lo..hi with edges rounded by r (r below half the smallest side).
Part round_box(Vec3 lo, Vec3 hi, float r) {
  const Vec3 c = (lo + hi) / 2, half = (hi - lo) / 2 - Vec3::Constant(r);
  return {Eigen::AlignedBox3f(lo, hi), [c, half, r](const Vec3& p) {
            const Vec3 q = (p - c).cwiseAbs() - half;
            return q.cwiseMax(0.0f).norm() + std::min(q.maxCoeff(), 0.0f) - r;
          }};
}

// Capped cone (a cylinder when ra == rb) on the segment a-b, radius ra at a and rb at b, with
// its rim rounded by `round` (Quilez's exact capped-cone distance).
Part cone(Vec3 a, Vec3 b, float ra, float rb, float round = 0) {
  const Vec3 u = (b - a).normalized();
  const Eigen::AlignedBox3f bounds(a.cwiseMin(b) - Vec3::Constant(std::max(ra, rb)),
                                   a.cwiseMax(b) + Vec3::Constant(std::max(ra, rb)));
  a += round * u;
  b -= round * u;
  ra -= round;
  rb -= round;
  return {bounds, [a, b, ra, rb, round](const Vec3& p) {
            const Vec3 ba = b - a, pa = p - a;
            const float rba = rb - ra, baba = ba.squaredNorm(), paba = pa.dot(ba) / baba;
            const float x = std::sqrt(std::max(pa.squaredNorm() - paba * paba * baba, 0.0f));
            const float cax = std::max(0.0f, x - (paba < 0.5f ? ra : rb)), cay = std::abs(paba - 0.5f) - 0.5f;
            const float k = rba * rba + baba, f = std::clamp((rba * (x - ra) + paba * baba) / k, 0.0f, 1.0f);
            const float cbx = x - ra - f * rba, cby = paba - f;
            const float s = cbx < 0 && cay < 0 ? -1.0f : 1.0f;
            return s * std::sqrt(std::min(cax * cax + cay * cay * baba, cbx * cbx + cby * cby * baba)) - round;
          }};
}

// The convex hull of a sphere of radius ra at a and one of radius rb at b (a capsule when
// ra == rb; Quilez's round cone).
Part round_cone(Vec3 a, Vec3 b, float ra, float rb) {
  const Eigen::AlignedBox3f bounds(a.cwiseMin(b) - Vec3::Constant(std::max(ra, rb)),
                                   a.cwiseMax(b) + Vec3::Constant(std::max(ra, rb)));
  return {bounds, [a, b, ra, rb](const Vec3& p) {
            const Vec3 ba = b - a, pa = p - a;
            const float l2 = ba.squaredNorm(), rr = ra - rb, a2 = l2 - rr * rr, il2 = 1 / l2;
            const float y = pa.dot(ba), z = y - l2;
            const float x2 = (pa * l2 - ba * y).squaredNorm(), y2 = y * y * l2, z2 = z * z * l2;
            const float k = (rr > 0 ? 1.0f : rr < 0 ? -1.0f : 0.0f) * rr * rr * x2;
            if ((z > 0 ? 1.0f : z < 0 ? -1.0f : 0.0f) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - rb;
            if ((y > 0 ? 1.0f : y < 0 ? -1.0f : 0.0f) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - ra;
            return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - ra;
          }};
}

// A convex polygon in the plane of axes (u, v), extruded along the third axis w over
// [w0, w1]. Outside it the distance to the polygon is bounded by the largest distance to an
// edge's line (exact along the edges, which is all the surface extraction needs).
Part prism(std::vector<Vec2> polygon, int u, int v, float w0, float w1) {
  const int w = 3 - u - v;
  double area = 0;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const Vec2 &a = polygon[i], &b = polygon[(i + 1) % polygon.size()];
    area += a.x() * b.y() - b.x() * a.y();
  }
  if (area < 0) std::reverse(polygon.begin(), polygon.end());  // counter-clockwise
  std::vector<Eigen::Vector3f> edges;                          // outward unit normal n, offset: n.p - offset
  Eigen::AlignedBox3f bounds;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const Vec2 &a = polygon[i], &b = polygon[(i + 1) % polygon.size()];
    const Vec2 n = Vec2(b.y() - a.y(), a.x() - b.x()).normalized();
    edges.emplace_back(n.x(), n.y(), n.dot(a));
    Vec3 corner;
    corner[u] = a.x();
    corner[v] = a.y();
    corner[w] = w0;
    bounds.extend(corner);
    corner[w] = w1;
    bounds.extend(corner);
  }
  const float wc = (w0 + w1) / 2, wh = (w1 - w0) / 2;
  return {bounds, [edges, u, v, w, wc, wh](const Vec3& p) {
            float d = -1e30f;
            for (const Eigen::Vector3f& e : edges) d = std::max(d, e.x() * p[u] + e.y() * p[v] - e.z());
            const float dw = std::abs(p[w] - wc) - wh;
            return Vec2(std::max(d, 0.0f), std::max(dw, 0.0f)).norm() + std::min(std::max(d, dw), 0.0f);
          }};
}

// The boundary of the union of the parts, sampled with spacing h (over the parts' bounds with a
// margin) and extracted by marching cubes: closed, manifold, outward counter-clockwise. A face
// belongs to the part nearest its centre.
Shape sdf_union_mesh(const std::vector<Part>& parts, float h) {
  Eigen::AlignedBox3f bounds;
  for (const Part& part : parts) bounds.extend(part.bounds);
  const Vec3 lo = bounds.min() - Vec3::Constant(2 * h);
  const Eigen::Vector3i n = ((bounds.max() - lo) / h).array().ceil().cast<int>() + 3;
  // Far from every part the field only needs its sign: parts are evaluated within `margin`
  // of their bounds, and every other sample keeps the value margin (outside).
  const float margin = 3 * h;
  ScalarGrid grid(n.x(), n.y(), n.z(), margin);
  for (const Part& part : parts) {
    const Eigen::Vector3i i0 = ((part.bounds.min() - lo).array() / h - margin / h).floor().cast<int>().cwiseMax(0);
    const Eigen::Vector3i i1 =
        ((part.bounds.max() - lo).array() / h + margin / h).ceil().cast<int>().cwiseMin(n.array() - 1);
    for (int k = i0.z(); k <= i1.z(); ++k)
      for (int j = i0.y(); j <= i1.y(); ++j)
        for (int i = i0.x(); i <= i1.x(); ++i) {
          float& value = grid(i, j, k);
          value = std::min(
              value, part.sdf(lo + h * Vec3(static_cast<float>(i), static_cast<float>(j), static_cast<float>(k))));
        }
  }
  // Marching cubes takes value > iso as inside. A sample on the surface itself would put
  // several vertices at one point; move it just outside.
  for (float& value : grid.values) value = std::abs(value) < 1e-3f * h ? -1e-3f * h : -value;
  MarchingCubesOptions options;
  options.iso = 0;
  TriangleMesh m = marching_cubes(grid, options);
  for (Vec3& v : m.vertices) v = lo + h * v;
  Shape shape{std::move(m), {}, static_cast<int>(parts.size())};
  for (const Eigen::Vector3i& f : shape.mesh.faces) {
    const Vec3 centre = (shape.mesh.vertices[f[0]] + shape.mesh.vertices[f[1]] + shape.mesh.vertices[f[2]]) / 3;
    int nearest = 0;
    float best = parts[0].sdf(centre);
    for (std::size_t i = 1; i < parts.size(); ++i) {
      const float d = parts[i].sdf(centre);
      if (d < best) {
        best = d;
        nearest = static_cast<int>(i);
      }
    }
    shape.face_part.push_back(nearest);
  }
  return shape;
}

// The grid spacing: a third of the thinnest part's thickness (so thin parts neither vanish nor
// break), but between min_cells and max_cells samples along the longest side. The designs keep
// their thinnest parts thick enough that the upper bound leaves them at least ~2.5 samples.
float spacing(const std::vector<Part>& parts, double thinnest, int min_cells = 64, int max_cells = 192) {
  Eigen::AlignedBox3f bounds;
  for (const Part& part : parts) bounds.extend(part.bounds);
  const float longest = bounds.sizes().maxCoeff();
  return std::clamp(static_cast<float>(thinnest) / 3, longest / max_cells, longest / min_cells);
}

bool chance(std::mt19937_64& rng, double p) { return uniform01(rng) < p; }

// --- Object categories ------------------------------------------------------------------------
// Units are roughly metres before normalisation; +y up, +z the front, the floor at y = 0.

// Seat on four legs with a backrest (a slab, or two posts with a top rail); optional arm rests
// and stretchers between the legs.
Shape make_chair(std::mt19937_64& rng) {
  const double hx = uniform(rng, 0.2, 0.3), hz = uniform(rng, 0.2, 0.3), height = uniform(rng, 0.38, 0.5);
  const double seat = uniform(rng, 0.03, 0.08), leg = uniform(rng, 0.03, 0.07), back = uniform(rng, 0.03, 0.08);
  const double top = height + seat + uniform(rng, 0.25, 0.6), inset = chance(rng, 0.5) ? uniform(rng, 0, 0.04) : 0;
  std::vector<Box> parts = {box(-hx, hx, height, height + seat, -hz, hz)};
  if (chance(rng, 0.6)) {
    parts.push_back(box(-hx, hx, height + seat, top, -hz, -hz + back));
  } else {  // frame: posts at the sides and a rail across the top
    const double post = uniform(rng, 0.03, 0.06), rail = uniform(rng, 0.05, 0.15);
    parts.push_back(box(-hx, -hx + post, height + seat, top, -hz, -hz + back));
    parts.push_back(box(hx - post, hx, height + seat, top, -hz, -hz + back));
    parts.push_back(box(-hx, hx, top - rail, top, -hz, -hz + back));
  }
  add_legs(parts, hx, hz, inset, leg, height);
  if (chance(rng, 0.3)) {  // side stretchers joining front and back legs
    const double y = uniform(rng, 0.08, 0.2) * height, t = std::min(leg, 0.03);
    for (double s : {-1.0, 1.0}) {
      const double x = s * (hx - inset);
      parts.push_back(box(std::min(x, x - s * leg), std::max(x, x - s * leg), y, y + t, -hz + inset, hz - inset));
    }
  }
  if (chance(rng, 0.4)) {  // arm rests: a front support and a horizontal arm on each side
    const double aw = uniform(rng, 0.03, 0.06), at = uniform(rng, 0.025, 0.05), front = uniform(rng, 0, 0.04);
    const double arm = height + seat + uniform(rng, 0.15, std::min(0.25, top - height - seat - 0.05));
    for (double s : {-1.0, 1.0}) {
      const double x0 = std::min(s * hx, s * (hx - aw)), x1 = std::max(s * hx, s * (hx - aw));
      parts.push_back(box(x0, x1, height + seat, arm, hz - front - aw, hz - front));
      parts.push_back(box(x0, x1, arm - at, arm, -hz, hz - front));
    }
  }
  return union_of_boxes(parts);
}

// A rectangular or round top on four legs (with an optional lower shelf) or on a central
// pedestal standing on a disc or a cross foot.
Shape make_table(std::mt19937_64& rng) {
  const bool round_top = chance(rng, 0.4), pedestal = chance(rng, 0.35);
  const double height = uniform(rng, 0.45, 0.8), leg = uniform(rng, 0.045, 0.1);
  // Sampled tops are thicker, for a grid coarse enough to keep the triangle count moderate.
  const double top = round_top || pedestal ? uniform(rng, 0.045, 0.08) : uniform(rng, 0.03, 0.07);
  double hx = uniform(rng, 0.4, 0.8), hz = uniform(rng, 0.25, 0.5);
  if (round_top) hz = hx = uniform(rng, 0.3, 0.6);
  if (pedestal) hx = std::min(hx, 1.3 * hz);  // one central column: not too long
  if (!round_top && !pedestal) {              // all boxes: exact
    const double inset = uniform(rng, 0, 0.1);
    std::vector<Box> parts = {box(-hx, hx, height, height + top, -hz, hz)};
    add_legs(parts, hx, hz, inset, leg, height);
    if (chance(rng, 0.3)) {
      const double y = uniform(rng, 0.1, 0.3) * height;
      parts.push_back(
          box(-hx + inset + leg / 2, hx - inset - leg / 2, y, y + top, -hz + inset + leg / 2, hz - inset - leg / 2));
    }
    return union_of_boxes(parts);
  }
  std::vector<Part> parts;
  if (round_top)
    parts.push_back(
        cone(v3(0, height, 0), v3(0, height + top, 0), static_cast<float>(hx), static_cast<float>(hx), 0.01f));
  else
    parts.push_back(round_box(v3(-hx, height, -hz), v3(hx, height + top, hz), 0.01f));
  double thinnest = top;
  if (pedestal) {
    const double column = uniform(rng, 0.04, 0.09), foot = uniform(rng, 0.04, 0.07);
    const double reach = uniform(rng, 0.35, 0.65) * std::min(hx, hz) + column;
    parts.push_back(
        cone(v3(0, foot / 2, 0), v3(0, height + top / 2, 0), static_cast<float>(column), static_cast<float>(column)));
    if (chance(rng, 0.5)) {
      parts.push_back(cone(v3(0, 0, 0), v3(0, foot, 0), static_cast<float>(reach),
                           static_cast<float>(reach * uniform(rng, 0.6, 1)), static_cast<float>(foot / 3)));
    } else {  // a cross of four feet
      const double w = uniform(rng, 0.05, 0.09);
      parts.push_back(round_box(v3(-reach, 0, -w / 2), v3(reach, foot, w / 2), 0.01f));
      parts.push_back(round_box(v3(-w / 2, 0, -reach), v3(w / 2, foot, reach), 0.01f));
      thinnest = std::min(thinnest, w);
    }
    thinnest = std::min(thinnest, foot);
  } else {  // four legs on the diagonals of a round top
    const double r = hx * uniform(rng, 0.45, 0.65);
    for (double sx : {-1.0, 1.0})
      for (double sz : {-1.0, 1.0})
        parts.push_back(round_box(v3(sx * r - leg / 2, 0, sz * r - leg / 2),
                                  v3(sx * r + leg / 2, height + top / 2, sz * r + leg / 2), 0.005f));
    thinnest = std::min(thinnest, leg);
  }
  return sdf_union_mesh(parts, spacing(parts, thinnest));
}

// A base between two arm rests, a backrest, 1 to 3 seat cushions, optional feet.
Shape make_sofa(std::mt19937_64& rng) {
  const double hx = uniform(rng, 0.7, 1.2), hz = uniform(rng, 0.35, 0.5);
  const double feet = chance(rng, 0.5) ? uniform(rng, 0.04, 0.12) : 0, seat = feet + uniform(rng, 0.25, 0.4);
  const double back = uniform(rng, 0.12, 0.28), back_top = seat + uniform(rng, 0.3, 0.55);
  const double arm = uniform(rng, 0.08, 0.25), arm_top = seat + uniform(rng, 0.12, 0.3);
  const double cushion = uniform(rng, 0.06, 0.14), front = uniform(rng, 0, 0.04), gap = uniform(rng, 0.005, 0.02);
  const int cushions = 1 + static_cast<int>(uniform_index(rng, 3));
  std::vector<Box> parts = {box(-hx + arm, hx - arm, feet, seat, -hz + back, hz),
                            box(-hx, hx, feet, back_top, -hz, -hz + back), box(-hx, -hx + arm, feet, arm_top, -hz, hz),
                            box(hx - arm, hx, feet, arm_top, -hz, hz)};
  const double x0 = -hx + arm, w = (2 * (hx - arm) - (cushions - 1) * gap) / cushions;
  for (int i = 0; i < cushions; ++i)
    parts.push_back(box(x0 + i * (w + gap), x0 + i * (w + gap) + w, seat, seat + cushion, -hz + back, hz - front));
  if (feet > 0) {
    const double f = uniform(rng, 0.04, 0.08), in = uniform(rng, 0.02, 0.08);
    for (double sx : {-1.0, 1.0})
      for (double sz : {-1.0, 1.0}) {
        const double x = sx * (hx - in), z = sz * (hz - in);
        parts.push_back(box(std::min(x, x - sx * f), std::max(x, x - sx * f), 0, feet, std::min(z, z - sz * f),
                            std::max(z, z - sz * f)));
      }
  }
  return union_of_boxes(parts);
}

// Bookcase: two sides, top and bottom boards, 2 to 5 shelves between, optional back panel and
// plinth.
Shape make_shelf(std::mt19937_64& rng) {
  const double hx = uniform(rng, 0.3, 0.65), hz = uniform(rng, 0.12, 0.25), height = uniform(rng, 0.6, 2.0);
  const double t = uniform(rng, 0.018, 0.04), plinth = chance(rng, 0.5) ? uniform(rng, 0.03, 0.1) : 0;
  const bool back = chance(rng, 0.6);
  const double bt = back ? uniform(rng, 0.006, 0.015) : 0, front = uniform(rng, 0, 0.03);
  const int shelves = 2 + static_cast<int>(uniform_index(rng, 4));
  std::vector<Box> parts = {box(-hx, -hx + t, 0, height, -hz, hz), box(hx - t, hx, 0, height, -hz, hz),
                            box(-hx, hx, height - t, height, -hz, hz),
                            box(-hx + t, hx - t, plinth, plinth + t, -hz, hz)};
  if (back) parts.push_back(box(-hx + t, hx - t, plinth + t, height - t, -hz, -hz + bt));
  const double space = (height - 2 * t - plinth - shelves * t) / (shelves + 1);
  for (int i = 1; i <= shelves; ++i) {
    const double y = plinth + t + i * space + (i - 1) * t;
    parts.push_back(box(-hx + t, hx - t, y, y + t, -hz + bt, hz - front));
  }
  return union_of_boxes(parts);
}

// Base disc, thin pole and a shade (a cone frustum or cylinder); a floor/table lamp with a
// straight pole or a desk lamp with a two-segment arm and a tilted shade.
Shape make_lamp(std::mt19937_64& rng) {
  const bool desk = chance(rng, 0.3);
  const double size = desk ? uniform(rng, 0.4, 0.9) : uniform(rng, 0.3, 1.6);  // about the height
  const double pole = size * uniform(rng, 0.012, 0.02), base_r = size * uniform(rng, 0.1, 0.25);
  const double base_h = size * uniform(rng, 0.025, 0.06), shade_h = size * uniform(rng, 0.15, 0.4);
  const double shade_r = size * uniform(rng, 0.1, 0.25);
  // Rims are rounded: the wide end of a flat cone is a sharp wedge that sampling would break.
  const float rim = static_cast<float>(1.5 * pole);
  const double shade_top = shade_r * (chance(rng, 0.25) ? 1.0 : uniform(rng, 0.4, 0.85));
  const auto f = [](double x) { return static_cast<float>(x); };
  std::vector<Part> parts = {
      cone(v3(0, 0, 0), v3(0, base_h, 0), f(base_r), f(base_r * uniform(rng, 0.7, 1)), f(base_h / 3))};
  if (!desk) {  // straight pole, shade on top
    parts.push_back(cone(v3(0, base_h / 2, 0), v3(0, size - shade_h / 2, 0), f(pole), f(pole)));
    parts.push_back(cone(v3(0, size - shade_h, 0), v3(0, size, 0), f(shade_r), f(shade_top), rim));
  } else {  // arm up and back, forearm forward, shade pointing down and forward
    const double a1 = size * uniform(rng, 0.35, 0.6), a2 = size * uniform(rng, 0.35, 0.6),
                 lean = uniform(rng, 0.0, 0.6);
    const Vec3 elbow = v3(0, base_h + a1 * std::cos(lean), -a1 * std::sin(lean));
    const double drop = uniform(rng, -0.4, 0.15);
    const Vec3 head = elbow + v3(0, -a2 * std::sin(drop), a2 * std::cos(drop));
    const double tilt = uniform(rng, 0.5, 1.3);  // from straight down towards the front
    const Vec3 axis = v3(0, -std::cos(tilt), std::sin(tilt));
    parts.push_back(round_cone(v3(0, base_h / 2, 0), elbow, f(pole), f(pole)));
    parts.push_back(round_cone(elbow, head, f(pole), f(pole)));
    parts.push_back(cone(head - f(0.1 * shade_h) * axis, head + f(0.7 * shade_h) * axis,
                         f(std::max(shade_top * 0.5, pole * 2)), f(shade_r), rim));
  }
  return sdf_union_mesh(parts, spacing(parts, std::min(2 * pole, base_h)));
}

// A hollow cylinder (possibly tapered) with a bottom and an open top, and a handle: part of a
// torus, cut where it enters the wall.
Shape make_mug(std::mt19937_64& rng) {
  const double height = uniform(rng, 0.07, 0.13), r = uniform(rng, 0.03, 0.055), taper = uniform(rng, 0.8, 1.05);
  const double wall = uniform(rng, 0.007, 0.011), bottom = uniform(rng, 0.007, 0.014);
  const double rb = r * taper;  // bottom radius; r at the top
  const auto outer_at = [&](double y) { return rb + (r - rb) * y / height; };
  const float fr = static_cast<float>(r), frb = static_cast<float>(rb);
  const Part outer = cone(v3(0, 0, 0), v3(0, height, 0), frb, fr, static_cast<float>(wall / 3));
  // The cavity continues above the rim so the top is open.
  const double above = height + 0.02, inner_top = outer_at(above) - wall;
  const Part cavity = cone(v3(0, bottom, 0), v3(0, above, 0), static_cast<float>(outer_at(bottom) - wall),
                           static_cast<float>(inner_top));
  const Part body{outer.bounds, [outer, cavity](const Vec3& p) { return std::max(outer.sdf(p), -cavity.sdf(p)); }};
  const double ring = uniform(rng, 0.25, 0.4) * height, tube = uniform(rng, 0.005, 0.009);
  const double yc = uniform(rng, 0.45, 0.55) * height;
  const double xc = outer_at(yc) + uniform(rng, -0.1, 0.3) * ring, ring_h = ring * uniform(rng, 1.0, 1.3);
  const float fxc = static_cast<float>(xc), fyc = static_cast<float>(yc), fring = static_cast<float>(ring),
              fring_h = static_cast<float>(std::min(ring_h, 0.45 * height - tube)), ftube = static_cast<float>(tube),
              fhalf = static_cast<float>(wall / 2);
  // An elliptical ring (semi-axes ring, ring_h) in the xy plane; its inner part is cut away
  // inside the wall's outer half, so nothing reaches into the cavity.
  const Part handle{Eigen::AlignedBox3f(v3(xc - ring - tube, yc - fring_h - tube, -tube),
                                        v3(xc + ring + tube, yc + fring_h + tube, tube)),
                    [=](const Vec3& p) {
                      const float dx = (p.x() - fxc) / fring, dy = (p.y() - fyc) / fring_h;
                      const float len = std::sqrt(dx * dx + dy * dy);
                      const float radial = (len - 1) * std::min(fring, fring_h);
                      const float torus = std::sqrt(radial * radial + p.z() * p.z()) - ftube;
                      return std::max(torus, fhalf - cavity.sdf(p));
                    }};
  return sdf_union_mesh({body, handle}, spacing({body, handle}, std::min({wall, bottom, 2 * tube}), 48, 72));
}

// A rounded body, a cabin (trapezoid profile) and four wheels.
Shape make_car(std::mt19937_64& rng) {
  const double hl = uniform(rng, 1.8, 2.5), hw = uniform(rng, 0.8, 1.0);  // half length (x), half width (z)
  const double wheel = uniform(rng, 0.3, 0.45), tyre = uniform(rng, 0.18, 0.3);
  const double clearance = uniform(rng, 0.15, 0.45) * wheel + 0.05, body_top = clearance + uniform(rng, 0.45, 0.8);
  const double cabin_h = uniform(rng, 0.35, 0.75), cabin_len = uniform(rng, 0.35, 0.85) * 2 * hl;
  const double cabin_back = -hl + uniform(rng, 0.05, 0.3) * (2 * hl - cabin_len), cabin_front = cabin_back + cabin_len;
  const double rake_front = uniform(rng, 0.1, 0.45) * cabin_len, rake_back = uniform(rng, 0.0, 0.3) * cabin_len;
  const double overhang = uniform(rng, 0.2, 0.45);
  const float round = static_cast<float>(uniform(rng, 0.05, 0.15));
  std::vector<Part> parts = {round_box(v3(-hl, clearance, -hw), v3(hl, body_top, hw), round)};
  const std::vector<Vec2> profile = {
      Vec2(static_cast<float>(cabin_back), static_cast<float>(body_top - 0.05)),
      Vec2(static_cast<float>(cabin_front), static_cast<float>(body_top - 0.05)),
      Vec2(static_cast<float>(cabin_front - rake_front), static_cast<float>(body_top + cabin_h)),
      Vec2(static_cast<float>(cabin_back + rake_back), static_cast<float>(body_top + cabin_h))};
  const double cabin_w = hw * uniform(rng, 0.8, 0.95);
  parts.push_back(prism(profile, 0, 1, static_cast<float>(-cabin_w), static_cast<float>(cabin_w)));
  const double wz = hw - tyre / 2 + uniform(rng, 0, 0.05);
  for (double sx : {-1.0, 1.0})
    for (double sz : {-1.0, 1.0}) {
      const double x = sx * (hl - overhang - wheel);
      parts.push_back(cone(v3(x, wheel, sz * (wz - tyre / 2)), v3(x, wheel, sz * (wz + tyre / 2)),
                           static_cast<float>(wheel), static_cast<float>(wheel), 0.04f));
    }
  return sdf_union_mesh(parts, spacing(parts, tyre));
}

// Fuselage (a capsule narrowing and rising to the tail), swept tapered wings, a tail fin and
// horizontal stabilisers (low or on top of the fin), optional engines under the wings.
Shape make_airplane(std::mt19937_64& rng) {
  const double half = 0.5, r = uniform(rng, 0.035, 0.07);  // fuselage length 1, nose at +x
  const double tail_r = r * uniform(rng, 0.3, 0.5), tail_up = uniform(rng, 0, 0.6) * (r - tail_r);
  const double body_end = -half * uniform(rng, 0.1, 0.5);  // where the tail cone starts
  std::vector<Part> parts = {
      round_cone(v3(half - r, 0, 0), v3(body_end, 0, 0), static_cast<float>(r), static_cast<float>(r)),
      round_cone(v3(body_end, 0, 0), v3(-half + tail_r, tail_up, 0), static_cast<float>(r),
                 static_cast<float>(tail_r))};
  // Wings: one trapezoid per side in the xz plane, root chord at z = 0 inside the fuselage.
  const double span = uniform(rng, 0.35, 0.75), root = uniform(rng, 0.12, 0.3), tip = root * uniform(rng, 0.25, 0.8);
  const double sweep = uniform(rng, 0, 0.7) * span, thick = uniform(rng, 0.028, 0.04);
  const double wing_x = uniform(rng, -0.05, 0.2), wing_y = uniform(rng, -0.6, 0.6) * (r - thick);
  const auto trapezoid = [](double x_root, double chord_root, double x_tip, double chord_tip, double s) {
    return std::vector<Vec2>{Vec2(static_cast<float>(x_root), 0),
                             Vec2(static_cast<float>(x_tip), static_cast<float>(s)),
                             Vec2(static_cast<float>(x_tip - chord_tip), static_cast<float>(s)),
                             Vec2(static_cast<float>(x_root - chord_root), 0)};
  };
  const float wy0 = static_cast<float>(wing_y - thick / 2), wy1 = static_cast<float>(wing_y + thick / 2);
  for (double s : {-1.0, 1.0})
    parts.push_back(
        prism(trapezoid(wing_x + root / 2, root, wing_x + root / 2 - sweep, tip, s * span), 0, 2, wy0, wy1));
  const int engines = static_cast<int>(uniform_index(rng, 3));  // 0, 1 or 2 per side
  const double engine_r = uniform(rng, 0.6, 1.0) * r * 0.55, engine_len = uniform(rng, 0.1, 0.2);
  for (int e = 0; e < engines; ++e) {
    const double z = span * (engines == 1 ? 0.4 : e == 0 ? 0.3 : 0.6);
    const double le = wing_x + root / 2 - sweep * z / span;  // the leading edge at z
    for (double s : {-1.0, 1.0}) {
      const Vec3 front = v3(le + 0.3 * engine_len, wing_y - thick / 2 - 0.6 * engine_r, s * z);
      parts.push_back(round_cone(front, front - v3(engine_len, 0, 0), static_cast<float>(engine_r),
                                 static_cast<float>(engine_r * 0.8)));
    }
  }
  // Tail: a vertical fin in the xy plane and stabilisers in the xz plane.
  const double fin_h = uniform(rng, 0.08, 0.2), fin_root = uniform(rng, 0.08, 0.18),
               fin_tip = fin_root * uniform(rng, 0.3, 0.8);
  const double fin_sweep = uniform(rng, 0.2, 0.8) * fin_h, fin_t = uniform(rng, 0.025, 0.035);
  const double tail_x = -half + tail_r;  // trailing edge of the roots, over the tail sphere's centre
  parts.push_back(
      prism({Vec2(static_cast<float>(tail_x), static_cast<float>(tail_up)),
             Vec2(static_cast<float>(tail_x + fin_root), static_cast<float>(tail_up)),
             Vec2(static_cast<float>(tail_x + fin_root - fin_sweep), static_cast<float>(tail_up + fin_h)),
             Vec2(static_cast<float>(tail_x + fin_root - fin_sweep - fin_tip), static_cast<float>(tail_up + fin_h))},
            0, 1, static_cast<float>(-fin_t / 2), static_cast<float>(fin_t / 2)));
  const double stab_span = uniform(rng, 0.12, 0.25), stab_t = uniform(rng, 0.025, 0.035);
  double stab_y = tail_up, stab_x = tail_x + fin_root, stab_root = uniform(rng, 0.7, 1.0) * fin_root;
  if (chance(rng, 0.3)) {  // T-tail: on top of the fin, within its tip chord
    stab_y = tail_up + fin_h - stab_t / 2;
    stab_x = tail_x + fin_root - fin_sweep;
    stab_root = fin_tip;
  }
  const double stab_tip = stab_root * uniform(rng, 0.4, 0.8), stab_sweep = uniform(rng, 0.1, 0.6) * stab_span;
  for (double s : {-1.0, 1.0})
    parts.push_back(prism(trapezoid(stab_x, stab_root, stab_x - stab_sweep, stab_tip, s * stab_span), 0, 2,
                          static_cast<float>(stab_y - stab_t / 2), static_cast<float>(stab_y + stab_t / 2)));
  return sdf_union_mesh(parts, spacing(parts, std::min({thick, fin_t, stab_t})));
}

// A long seat of one board or 2-4 slats on two cross beams, on four or six legs or two side
// panels; optional backrest (a board or slats between two posts) and arm rests.
Shape make_bench(std::mt19937_64& rng) {
  const double hx = uniform(rng, 0.5, 1.0), hz = uniform(rng, 0.15, 0.3), seat_y = uniform(rng, 0.35, 0.5);
  const double t = uniform(rng, 0.025, 0.06), beam = uniform(rng, 0.03, 0.06), leg = uniform(rng, 0.04, 0.08);
  const double inset = uniform(rng, 0.02, 0.15);
  const double x0 = -hx + inset, x1 = hx - inset;  // outer faces of the end beams
  std::vector<Box> parts = {box(x0, x0 + leg, seat_y - beam, seat_y, -hz, hz),
                            box(x1 - leg, x1, seat_y - beam, seat_y, -hz, hz)};
  const int slats = chance(rng, 0.5) ? 1 : 2 + static_cast<int>(uniform_index(rng, 3));
  const double gap = slats > 1 ? uniform(rng, 0.01, 0.03) : 0, w = (2 * hz - (slats - 1) * gap) / slats;
  for (int i = 0; i < slats; ++i)
    parts.push_back(box(-hx, hx, seat_y, seat_y + t, -hz + i * (w + gap), -hz + i * (w + gap) + w));
  const double legs = uniform01(rng);
  if (legs < 0.35) {  // side panels
    for (double x : {x0, x1 - leg}) parts.push_back(box(x, x + leg, 0, seat_y - beam, -hz, hz));
  } else {
    const double lz = hz - uniform(rng, 0, 0.4) * hz;  // legs' outer z
    std::vector<double> xs = {x0, x1 - leg};
    if (legs > 0.8 && hx > 0.7) {  // a middle pair on a centre beam
      xs.push_back(-leg / 2);
      parts.push_back(box(-leg / 2, leg / 2, seat_y - beam, seat_y, -hz, hz));
    }
    for (double x : xs)
      for (double s : {-1.0, 1.0})
        parts.push_back(box(x, x + leg, 0, seat_y - beam, std::min(s * lz, s * (lz - leg)), std::max(s * lz, s * (lz - leg))));
  }
  if (chance(rng, 0.6)) {  // backrest between posts over the end beams
    const double top = seat_y + t + uniform(rng, 0.25, 0.5), post = uniform(rng, 0.03, 0.05);
    for (double x : {x0, x1 - leg}) parts.push_back(box(x, x + leg, seat_y, top, -hz, -hz + post));
    const int boards = 1 + static_cast<int>(uniform_index(rng, 3));
    const double bh = (top - seat_y - t - 0.05) / (2 * boards - 1);
    for (int i = 0; i < boards; ++i) {
      const double y = top - bh * (2 * i + 1);
      parts.push_back(box(x0, x1, y, y + bh, -hz, -hz + post * uniform(rng, 0.5, 1.0)));
    }
    if (chance(rng, 0.4)) {  // arm rests on front supports
      const double arm_y = seat_y + t + uniform(rng, 0.15, 0.22), at = uniform(rng, 0.025, 0.04);
      for (double x : {x0, x1 - leg}) {
        parts.push_back(box(x, x + leg, seat_y - beam, arm_y, hz - post, hz));
        parts.push_back(box(x, x + leg, arm_y - at, arm_y, -hz, hz));
      }
    }
  }
  return union_of_boxes(parts);
}

// A body on a plinth, on short legs or on the floor, with a front of 1-2 doors, 2-5 drawers
// or drawers over doors, each panel standing out with a knob; optional overhanging top.
Shape make_cabinet(std::mt19937_64& rng) {
  const double hx = uniform(rng, 0.25, 0.6), hz = uniform(rng, 0.18, 0.35), height = uniform(rng, 0.4, 1.5);
  const double base = uniform01(rng) < 0.4 ? 0 : uniform(rng, 0.04, 0.15);
  const bool legs = base > 0 && chance(rng, 0.5);
  std::vector<Box> parts = {box(-hx, hx, base, height, -hz, hz)};
  if (legs) {
    add_legs(parts, hx, hz, uniform(rng, 0, 0.04), uniform(rng, 0.03, 0.06), base);
  } else if (base > 0) {
    const double in = uniform(rng, 0.01, 0.04);
    parts.push_back(box(-hx + in, hx - in, 0, base, -hz + in, hz - in));
  }
  double front_top = height;
  if (chance(rng, 0.5)) {
    const double over = uniform(rng, 0.005, 0.04), tt = uniform(rng, 0.02, 0.05);
    parts.push_back(box(-hx - over, hx + over, height, height + tt, -hz - over, hz + over * 2));
  }
  const double d = uniform(rng, 0.006, 0.02), gap = uniform(rng, 0.006, 0.015), margin = uniform(rng, 0.01, 0.03);
  const double knob = uniform(rng, 0.015, 0.03), knob_d = uniform(rng, 0.01, 0.03);
  // Rows of panels from the top; each row has 1 or 2 panels.
  const double kind = uniform01(rng);
  const int drawers = kind < 0.35 ? 0 : kind < 0.7 ? 2 + static_cast<int>(uniform_index(rng, 4)) : 1 + static_cast<int>(uniform_index(rng, 2));
  const bool doors = kind < 0.35 || kind >= 0.7;
  const double y_lo = base + margin, y_hi = front_top - margin;
  const double door_h = doors ? (drawers ? uniform(rng, 0.4, 0.7) : 1.0) * (y_hi - y_lo) : 0;
  const double drawer_h = drawers ? (y_hi - y_lo - door_h - (doors ? gap : 0) - (drawers - 1) * gap) / drawers : 0;
  const auto panel = [&](double xa, double xb, double ya, double yb, bool centre_knob) {
    parts.push_back(box(xa, xb, ya, yb, hz, hz + d));
    const double kx = centre_knob ? (xa + xb) / 2 : (xa < 0 ? xb - 2 * knob : xa + 2 * knob);
    const double ky = centre_knob ? yb - std::min(0.5 * (yb - ya), 0.06) : (ya + yb) / 2;
    parts.push_back(box(kx - knob / 2, kx + knob / 2, ky - knob / 2, ky + knob / 2, hz + d, hz + d + knob_d));
  };
  double y = y_hi;
  for (int i = 0; i < drawers; ++i, y -= drawer_h + gap) panel(-hx + margin, hx - margin, y - drawer_h, y, true);
  if (doors) {
    const double ya = y_lo, yb = y_lo + door_h;
    if (chance(rng, 0.5) || hx < 0.3) {
      panel(-hx + margin, hx - margin, ya, yb, false);
    } else {
      panel(-hx + margin, -gap / 2, ya, yb, false);
      panel(gap / 2, hx - margin, ya, yb, false);
    }
  }
  return union_of_boxes(parts);
}

// A flat panel (optionally with a deep back, CRT-like) with a recessed-looking glass, on a
// neck and foot, on two feet, or standing on its own base.
Shape make_display(std::mt19937_64& rng) {
  const double hx = uniform(rng, 0.25, 0.6), hy = hx * uniform(rng, 0.5, 0.85), t = uniform(rng, 0.015, 0.05);
  const double bezel = uniform(rng, 0.01, 0.04), lift = uniform(rng, 0.04, 0.25);
  const double y0 = lift, y1 = lift + 2 * hy;
  std::vector<Box> parts = {box(-hx, hx, y0, y1, -t, 0), box(-hx + bezel, hx - bezel, y0 + bezel, y1 - bezel, 0, 0.004)};
  if (chance(rng, 0.35)) {  // a deep back
    const double depth = uniform(rng, 0.05, 0.35), shrink = uniform(rng, 0.5, 0.85);
    parts.push_back(box(-hx * shrink, hx * shrink, y0 + hy * (1 - shrink), y1 - hy * (1 - shrink), -t - depth, -t));
  }
  const double stand = uniform01(rng), foot_t = uniform(rng, 0.015, 0.04);
  if (stand < 0.55) {  // neck behind the panel, on a foot plate
    const double nw = uniform(rng, 0.02, 0.08), nd = uniform(rng, 0.02, 0.05);
    const double fw = uniform(rng, 0.12, 0.5) * hx + nw, fd = uniform(rng, 0.08, 0.2);
    const double nz0 = -t - nd, nz1 = -t / 2;
    parts.push_back(box(-nw, nw, foot_t, y0 + hy * uniform(rng, 0.3, 1.2), nz0, nz1));
    parts.push_back(box(-fw, fw, 0, foot_t, (nz0 + nz1) / 2 - fd, (nz0 + nz1) / 2 + fd));
  } else if (stand < 0.8) {  // two feet under the panel's ends
    const double fx = hx * uniform(rng, 0.6, 0.9), fw = uniform(rng, 0.02, 0.05), fd = uniform(rng, 0.06, 0.15);
    for (double s : {-1.0, 1.0}) {
      parts.push_back(box(s * fx - fw, s * fx + fw, foot_t, y0 + bezel, -t, 0));
      parts.push_back(box(s * fx - fw, s * fx + fw, 0, foot_t, -t / 2 - fd, -t / 2 + fd));
    }
  } else {  // a box base the panel stands on
    const double bw = hx * uniform(rng, 0.3, 1.0), bd = uniform(rng, 0.04, 0.12);
    parts.push_back(box(-bw, bw, 0, y0, -t / 2 - bd, -t / 2 + bd));
  }
  return union_of_boxes(parts);
}

// A rounded box (bookshelf or tower proportions) or a cylinder, with 1-3 drivers on the front
// (cones standing out), an optional tweeter and feet.
Shape make_loudspeaker(std::mt19937_64& rng) {
  const auto f = [](double x) { return static_cast<float>(x); };
  const double hx = uniform(rng, 0.1, 0.25), height = uniform(rng, 0.25, 1.1), hz = uniform(rng, 0.1, 0.25);
  const double base = chance(rng, 0.35) ? uniform(rng, 0.02, 0.06) : 0;
  const bool cylinder = chance(rng, 0.25);
  std::vector<Part> parts;
  const double front = cylinder ? hx : hz;
  if (cylinder)
    parts.push_back(cone(v3(0, base, 0), v3(0, base + height, 0), f(hx), f(hx * uniform(rng, 0.8, 1)), f(0.02)));
  else
    parts.push_back(round_box(v3(-hx, base, -hz), v3(hx, base + height, hz), f(uniform(rng, 0.005, 0.3 * std::min(hx, hz)))));
  const int drivers = 1 + static_cast<int>(uniform_index(rng, std::min<std::uint64_t>(3, 1 + static_cast<std::uint64_t>(height / (1.5 * hx)))));
  const double r = hx * uniform(rng, 0.55, 0.85), out = uniform(rng, 0.01, 0.03);
  const double pitch = std::min(2.3 * r, (height - 0.1) / drivers);
  const double r_fit = std::min(r, 0.45 * pitch);
  for (int i = 0; i < drivers; ++i) {
    const double y = base + 0.05 + pitch * (i + 0.5);
    parts.push_back(cone(v3(0, y, front - 0.02), v3(0, y, front + out), f(r_fit), f(r_fit * uniform(rng, 0.7, 1)), f(0.005)));
  }
  if (chance(rng, 0.6)) {  // tweeter above the drivers
    const double y = base + 0.05 + pitch * drivers + 0.3 * r_fit;
    if (y + 0.4 * r_fit < base + height - 0.01)
      parts.push_back(round_cone(v3(0, y, front - 0.02), v3(0, y, front + out * 0.5), f(0.35 * r_fit), f(0.3 * r_fit)));
  }
  if (base > 0)
    for (double sx : {-1.0, 1.0})
      for (double sz : {-1.0, 1.0})
        parts.push_back(cone(v3(sx * hx * 0.7, 0, sz * front * 0.7), v3(sx * hx * 0.7, base + 0.01, sz * front * 0.7),
                             f(0.2 * std::min(hx, front)), f(0.2 * std::min(hx, front)), f(0.004)));
  return sdf_union_mesh(parts, spacing(parts, 0.045, 64, 128));  // drivers may blur: they sit on the body
}

// Barrel along +x from a receiver, a stock (trapezoid profile) and a slanted grip; optional
// magazine, handguard and scope on two mounts.
Shape make_rifle(std::mt19937_64& rng) {
  const auto f = [](double x) { return static_cast<float>(x); };
  const double rl = uniform(rng, 0.2, 0.35), rh = uniform(rng, 0.05, 0.08), rw = uniform(rng, 0.025, 0.04);
  const double barrel = uniform(rng, 0.3, 0.6), br = uniform(rng, 0.01, 0.018), by = rh * uniform(rng, 0.55, 0.8);
  std::vector<Part> parts = {round_box(v3(0, 0, -rw), v3(rl, rh, rw), f(0.006)),
                             cone(v3(rl - 0.02, by, 0), v3(rl + barrel, by, 0), f(br), f(br * uniform(rng, 0.7, 1)))};
  // Stock: from the receiver's back, dropping towards the butt.
  const double sl = uniform(rng, 0.2, 0.35), drop = uniform(rng, 0.0, 0.08), butt = uniform(rng, 0.08, 0.15);
  const double sw = rw * uniform(rng, 0.6, 0.9);
  parts.push_back(prism({Vec2(f(0.02), f(rh)), Vec2(f(-sl), f(rh - drop)), Vec2(f(-sl), f(rh - drop - butt)),
                         Vec2(f(0.02), f(rh * 0.3))},
                        0, 1, f(-sw), f(sw)));
  // Grip below the receiver's back half, slanted backwards.
  const double gx = rl * uniform(rng, 0.2, 0.4), gl = uniform(rng, 0.07, 0.12), gw = uniform(rng, 0.025, 0.04);
  parts.push_back(prism({Vec2(f(gx), f(0.01)), Vec2(f(gx + gw), f(0.01)), Vec2(f(gx + gw - 0.4 * gl), f(-gl)),
                         Vec2(f(gx - 0.4 * gl), f(-gl))},
                        0, 1, f(-rw * 0.8), f(rw * 0.8)));
  if (chance(rng, 0.7)) {  // magazine, straight or raked forward
    const double mx = rl * uniform(rng, 0.55, 0.75), ml = uniform(rng, 0.06, 0.18), mw = uniform(rng, 0.03, 0.05),
                 rake = uniform(rng, 0, 0.5) * ml;
    parts.push_back(prism({Vec2(f(mx), f(0.01)), Vec2(f(mx + mw), f(0.01)), Vec2(f(mx + mw + rake), f(-ml)),
                           Vec2(f(mx + rake), f(-ml))},
                          0, 1, f(-rw * 0.7), f(rw * 0.7)));
  }
  if (chance(rng, 0.6)) {  // handguard around the barrel's first part
    const double hl = barrel * uniform(rng, 0.3, 0.7), hr = br + uniform(rng, 0.01, 0.025);
    parts.push_back(round_cone(v3(rl - 0.01, by, 0), v3(rl + hl, by, 0), f(hr), f(hr * 0.9)));
  }
  if (chance(rng, 0.5)) {  // scope on two mounts
    const double sr = uniform(rng, 0.015, 0.03), sy = rh + 0.02 + sr, s0 = rl * 0.1, s1 = rl * uniform(rng, 0.8, 1.2);
    parts.push_back(round_cone(v3(s0, sy, 0), v3(s1, sy, 0), f(sr), f(sr * uniform(rng, 1.0, 1.4))));
    for (double x : {s0 + 0.03, s1 - 0.03}) parts.push_back(round_box(v3(x - 0.012, rh - 0.005, -0.01), v3(x + 0.012, sy, 0.01), f(0.003)));
  }
  return sdf_union_mesh(parts, spacing(parts, std::min(2 * br, 0.02)));
}

// A handset standing upright, screen to +z: a rounded slab with a screen standing out a
// little, or a keypad phone (screen above a grid of keys); optional camera bump and side
// buttons.
Shape make_telephone(std::mt19937_64& rng) {
  const auto f = [](double x) { return static_cast<float>(x); };
  const double h = 1.0, hw = h * uniform(rng, 0.22, 0.36), th = h * uniform(rng, 0.035, 0.1);
  const double round = std::min(hw, th / 2) * uniform(rng, 0.3, 0.9);
  std::vector<Part> parts = {round_box(v3(-hw, 0, -th / 2), v3(hw, h, th / 2), f(round))};
  const double bezel = uniform(rng, 0.02, 0.06), out = uniform(rng, 0.006, 0.012);
  const bool keypad = chance(rng, 0.3);
  const double screen_lo = keypad ? h * uniform(rng, 0.45, 0.6) : bezel * 2;
  parts.push_back(round_box(v3(-hw + bezel, screen_lo, th / 2 - 0.01), v3(hw - bezel, h - bezel * 2, th / 2 + out), f(0.004)));
  if (keypad) {
    const double kw = (2 * (hw - bezel) - 2 * 0.02) / 3, kh = (screen_lo - 0.08) / 4 - 0.02;
    for (int row = 0; row < 4; ++row)
      for (int col = 0; col < 3; ++col) {
        const double x = -hw + bezel + col * (kw + 0.02), y = 0.05 + row * (kh + 0.02);
        parts.push_back(round_box(v3(x, y, th / 2 - 0.01), v3(x + kw, y + kh, th / 2 + out), f(0.004)));
      }
  }
  if (chance(rng, 0.5)) {  // camera bump on the back
    const double cs = hw * uniform(rng, 0.25, 0.6), cy = h * uniform(rng, 0.75, 0.88);
    const double cx = chance(rng, 0.5) ? 0.0 : -hw + bezel + cs / 2 + 0.02;
    parts.push_back(round_box(v3(cx - cs / 2, cy - cs / 2, -th / 2 - out * 1.5), v3(cx + cs / 2, cy + cs / 2, -th / 2 + 0.01),
                              f(std::min(0.3 * cs, 0.004))));
  }
  if (chance(rng, 0.5)) {  // side buttons
    const double bl = uniform(rng, 0.05, 0.12);
    for (double y : {h * 0.7, h * 0.55})
      parts.push_back(round_box(v3(hw - 0.01, y - bl / 2, -th * 0.2), v3(hw + 0.01, y + bl / 2, th * 0.2), f(0.004)));
  }
  return sdf_union_mesh(parts, spacing(parts, std::max(0.02, std::min(th, 3 * out)), 64, 160));
}

// A hull (pointed bow at +x, a narrower lower part), 1-3 stepped deck cabins, and a funnel,
// a mast with a sail, or neither.
Shape make_vessel(std::mt19937_64& rng) {
  const auto f = [](double x) { return static_cast<float>(x); };
  const double hl = 0.5, hw = uniform(rng, 0.07, 0.16), hh = uniform(rng, 0.05, 0.15);
  const double bow = hl - uniform(rng, 0.15, 0.35), stern = uniform(rng, 0.6, 1.0) * hw;
  const auto hull = [&](double s) {  // the hull's plan (x, z), scaled across by s
    return std::vector<Vec2>{Vec2(f(-hl), f(-stern * s)), Vec2(f(bow), f(-hw * s)), Vec2(f(hl), 0), Vec2(f(bow), f(hw * s)),
                             Vec2(f(-hl), f(stern * s))};
  };
  const double keel = uniform(rng, 0.5, 0.8);
  std::vector<Part> parts = {prism(hull(1), 0, 2, f(hh * 0.45), f(hh)), prism(hull(keel), 0, 2, 0, f(hh * 0.5))};
  double thinnest = hh * 0.45;
  const int cabins = static_cast<int>(uniform_index(rng, 4));  // 0-3, each above and shorter than the last
  double cx0 = -hl * uniform(rng, 0.5, 0.85), cx1 = cx0 + uniform(rng, 0.25, 0.6), cy = hh, cw = hw * uniform(rng, 0.5, 0.8);
  for (int i = 0; i < cabins; ++i) {
    const double ch = uniform(rng, 0.03, 0.07);
    parts.push_back(round_box(v3(cx0, cy - 0.01, -cw), v3(cx1, cy + ch, cw), f(0.006)));
    cy += ch;
    const double shrink = uniform(rng, 0.1, 0.3) * (cx1 - cx0);
    cx0 += shrink * uniform(rng, 0.3, 0.7);
    cx1 -= shrink * uniform(rng, 0.3, 0.7);
    cw *= uniform(rng, 0.7, 0.95);
    thinnest = std::min(thinnest, ch);
  }
  const double top = uniform01(rng);
  if (top < 0.35 && cabins > 0) {  // funnel on the top cabin
    const double fr = uniform(rng, 0.02, 0.04), fx = (cx0 + cx1) / 2;
    parts.push_back(cone(v3(fx, cy - 0.01, 0), v3(fx, cy + uniform(rng, 0.05, 0.12), 0), f(fr), f(fr * 0.85), f(0.004)));
  } else if (top < 0.75) {  // mast and a triangular sail behind it
    const double mr = uniform(rng, 0.01, 0.015), mx = uniform(rng, -0.05, 0.2), mh = uniform(rng, 0.3, 0.7);
    parts.push_back(cone(v3(mx, hh * 0.5, 0), v3(mx, hh + mh, 0), f(mr), f(mr * 0.8)));
    if (chance(rng, 0.7)) {
      const double boom = uniform(rng, 0.2, 0.45), st = 0.02;
      parts.push_back(prism({Vec2(f(mx), f(hh + 0.04)), Vec2(f(mx - boom), f(hh + 0.04)), Vec2(f(mx), f(hh + mh * 0.95))},
                            0, 1, f(-st / 2), f(st / 2)));
      thinnest = std::min(thinnest, st);
    }
    thinnest = std::min(thinnest, 1.6 * mr);
  }
  return sdf_union_mesh(parts, spacing(parts, thinnest, 64, 160));
}

Shape make_ellipsoid(std::mt19937_64& rng) {
  TriangleMesh m = icosphere(3);  // 1280 triangles on the unit sphere
  const Eigen::Vector3f axes(static_cast<float>(uniform(rng, 0.3, 1)), static_cast<float>(uniform(rng, 0.3, 1)),
                             static_cast<float>(uniform(rng, 0.3, 1)));
  for (Eigen::Vector3f& v : m.vertices) v = v.cwiseProduct(axes);
  transform(m, random_rotation(rng));
  return one_part(std::move(m));
}

Shape make_cylinder(std::mt19937_64& rng) {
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
  return one_part(std::move(m));
}

Shape make_torus(std::mt19937_64& rng) {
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
  return one_part(std::move(m));
}

}  // namespace

const std::vector<std::string>& synth_categories() {
  static const std::vector<std::string> names = {"airplane", "bench",    "cabinet", "car",   "chair",
                                                 "display",  "lamp",     "loudspeaker", "rifle", "sofa",
                                                 "table",    "telephone", "vessel"};
  return names;
}

const std::vector<std::string>& synth_demo_categories() {
  static const std::vector<std::string> names = {"chair", "table", "sofa", "shelf", "lamp", "mug", "car", "airplane"};
  return names;
}

const std::vector<std::string>& synth_primitive_categories() {
  static const std::vector<std::string> names = {"box", "ellipsoid", "cylinder", "torus"};
  return names;
}

SynthObject synth_object(const std::string& category, std::uint64_t seed) {
  using Maker = Shape (*)(std::mt19937_64&);
  static const std::map<std::string, Maker> makers = {
      {"chair", make_chair},         {"table", make_table},       {"sofa", make_sofa},
      {"shelf", make_shelf},         {"lamp", make_lamp},         {"mug", make_mug},
      {"car", make_car},             {"airplane", make_airplane}, {"bench", make_bench},
      {"cabinet", make_cabinet},     {"display", make_display},   {"loudspeaker", make_loudspeaker},
      {"rifle", make_rifle},         {"telephone", make_telephone}, {"vessel", make_vessel},
      {"box", make_box},             {"ellipsoid", make_ellipsoid}, {"cylinder", make_cylinder},
      {"torus", make_torus}};
  const auto it = makers.find(category);
  if (it == makers.end()) throw Error("synth: unknown category '" + category + "'");
  std::mt19937_64 rng(seed);
  Shape shape = it->second(rng);
  normalize_mesh(shape.mesh);
  // Faces that repeat a vertex are dropped by the mesh writer; dropped here too, the face
  // materials stay aligned with the faces a reader sees.
  std::size_t kept = 0;
  for (std::size_t f = 0; f < shape.mesh.faces.size(); ++f) {
    const Eigen::Vector3i& v = shape.mesh.faces[f];
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) continue;
    shape.mesh.faces[kept] = v;
    shape.face_part[kept++] = shape.face_part[f];
  }
  shape.mesh.faces.resize(kept);
  shape.face_part.resize(kept);
  // Materials from a stream of their own, so that the shapes stay those of earlier versions.
  std::mt19937_64 look(derive_seed(seed, "appearance"));
  return {std::move(shape.mesh), {random_materials(shape.parts, look), std::move(shape.face_part)}};
}

TriangleMesh synth_mesh(const std::string& category, std::uint64_t seed) { return synth_object(category, seed).mesh; }

std::vector<std::string> write_synth_dataset(const std::string& out_dir, const SynthOptions& options) {
  if (options.per_category < 1)
    throw Error("synth: need at least one object per category, got " + std::to_string(options.per_category));
  const std::vector<std::string>& categories = options.categories.empty() ? synth_categories() : options.categories;
  const auto listed = [](const std::vector<std::string>& names, const std::string& c) {
    return std::find(names.begin(), names.end(), c) != names.end();
  };
  for (const std::string& c : categories)
    if (!listed(synth_categories(), c) && !listed(synth_demo_categories(), c) &&
        !listed(synth_primitive_categories(), c))
      throw Error("synth: unknown category '" + c + "'");
  std::vector<std::string> written;
  for (const std::string& category : categories) {
    const std::filesystem::path dir = std::filesystem::path(out_dir) / category;
    std::filesystem::create_directories(dir);
    for (int i = 0; i < options.per_category; ++i) {
      char id[16];
      std::snprintf(id, sizeof id, "%04d", i);
      const std::string path = (dir / (std::string(id) + ".obj")).string();
      const SynthObject object = synth_object(category, derive_seed(options.seed, category + "/" + id));
      write_mesh(path, object.mesh);
      write_appearance(appearance_path(path), object.appearance);
      written.push_back(path);
    }
  }
  return written;
}

}  // namespace rayonet::data

#include "core/geometry/inside.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <map>
#include <thread>
#include <unordered_map>

#include "runtime/error.hpp"

namespace rayonet {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kLeafSize = 4;
constexpr std::size_t kChunk = 512;  // queries per work item handed to a thread

// 2D orientation of p against the directed edge u -> v, computed from the lexicographically
// smaller end point so that orient(u, v, p) == -orient(v, u, p) exactly: the two triangles
// sharing an edge always agree on which side a point is.
double orient(const Eigen::Vector2d& u, const Eigen::Vector2d& v, const Eigen::Vector2d& p) {
  const bool forward = u.x() < v.x() || (u.x() == v.x() && u.y() < v.y());
  const Eigen::Vector2d& s = forward ? u : v;
  const Eigen::Vector2d& e = forward ? v : u;
  const double o = (e.x() - s.x()) * (p.y() - s.y()) - (e.y() - s.y()) * (p.x() - s.x());
  return forward ? o : -o;
}

// Tie rule for points exactly on an edge of a counter-clockwise triangle: the edge owns them
// when it is a "top" or "left" edge; the opposite directed edge of the neighbour then does not.
bool top_left(const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
  const Eigen::Vector2d d = v - u;
  return d.y() < 0 || (d.y() == 0 && d.x() > 0);
}

// Runs body(i) for i in [0, n) on `threads` threads, in chunks taken from a shared counter.
template <class Body>
void parallel_for(std::size_t n, int threads, const Body& body) {
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const std::size_t chunks = (n + kChunk - 1) / kChunk;
  const int workers = static_cast<int>(std::min<std::size_t>(threads > 0 ? threads : hw, std::max<std::size_t>(chunks, 1)));
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t c = next++; c < chunks; c = next++)
      for (std::size_t i = c * kChunk, end = std::min(n, i + kChunk); i < end; ++i) body(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < workers; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
}

}  // namespace

bool is_watertight(const TriangleMesh& mesh) {
  if (mesh.faces.empty()) return false;
  const std::size_t nv = mesh.vertices.size();
  // Weld vertices at identical positions: files often split them (normals, texture seams).
  std::map<std::array<float, 3>, int> by_position;
  std::vector<int> weld(nv);
  for (std::size_t i = 0; i < nv; ++i) {
    const Eigen::Vector3f& v = mesh.vertices[i];
    weld[i] = by_position.emplace(std::array<float, 3>{v.x(), v.y(), v.z()}, static_cast<int>(by_position.size()))
                  .first->second;
  }
  std::unordered_map<std::uint64_t, int> directed;  // (from, to) -> count
  auto key = [](int a, int b) { return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b); };
  for (const Eigen::Vector3i& f : mesh.faces) {
    for (int k = 0; k < 3; ++k)
      if (f[k] < 0 || static_cast<std::size_t>(f[k]) >= nv) return false;
    const int a = weld[static_cast<std::size_t>(f[0])], b = weld[static_cast<std::size_t>(f[1])],
              c = weld[static_cast<std::size_t>(f[2])];
    if (a == b || b == c || a == c) continue;  // a collapsed triangle neither opens nor closes
    ++directed[key(a, b)];
    ++directed[key(b, c)];
    ++directed[key(c, a)];
  }
  if (directed.empty()) return false;
  for (const auto& [k, count] : directed) {
    const auto reverse = directed.find((k << 32) | (k >> 32));
    if (count != 1 || reverse == directed.end() || reverse->second != 1) return false;
  }
  return true;
}

InsideTester::InsideTester(const TriangleMesh& mesh) : watertight_(is_watertight(mesh)) {
  const std::size_t nv = mesh.vertices.size();
  tri_.reserve(mesh.faces.size());
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    const Eigen::Vector3i& f = mesh.faces[i];
    for (int k = 0; k < 3; ++k)
      if (f[k] < 0 || static_cast<std::size_t>(f[k]) >= nv)
        throw Error("InsideTester: face " + std::to_string(i) + " indexes vertex " + std::to_string(f[k]) + " of " +
                    std::to_string(nv));
    tri_.push_back({mesh.vertices[static_cast<std::size_t>(f[0])].cast<double>(),
                    mesh.vertices[static_cast<std::size_t>(f[1])].cast<double>(),
                    mesh.vertices[static_cast<std::size_t>(f[2])].cast<double>()});
  }
  if (tri_.empty()) return;  // nothing is inside an empty mesh
  std::vector<Eigen::Vector3d> centres;
  centres.reserve(tri_.size());
  for (const Triangle& t : tri_) centres.push_back((t.a + t.b + t.c) / 3);
  std::vector<int> order(tri_.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  nodes_.reserve(2 * tri_.size() / kLeafSize + 1);
  build(0, static_cast<int>(tri_.size()), centres, order);
  std::vector<Triangle> sorted;
  sorted.reserve(tri_.size());
  for (int i : order) sorted.push_back(tri_[static_cast<std::size_t>(i)]);
  tri_ = std::move(sorted);
}

int InsideTester::build(int first, int count, const std::vector<Eigen::Vector3d>& centres, std::vector<int>& order) {
  Node n;
  n.lo = Eigen::Vector3d::Constant(INFINITY);
  n.hi = Eigen::Vector3d::Constant(-INFINITY);
  Eigen::AlignedBox3d centre_box;
  Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
  double area = 0;
  n.normal.setZero();
  for (int i = first; i < first + count; ++i) {
    const Triangle& t = tri_[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])];
    for (const Eigen::Vector3d* v : {&t.a, &t.b, &t.c}) {
      n.lo = n.lo.cwiseMin(*v);
      n.hi = n.hi.cwiseMax(*v);
    }
    const Eigen::Vector3d an = 0.5 * (t.b - t.a).cross(t.c - t.a);
    n.normal += an;
    area += an.norm();
    weighted += an.norm() * (t.a + t.b + t.c) / 3;
    centre_box.extend(centres[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])]);
  }
  n.centroid = area > 0 ? Eigen::Vector3d(weighted / area) : Eigen::Vector3d(0.5 * (n.lo + n.hi));
  for (int i = first; i < first + count; ++i) {
    const Triangle& t = tri_[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])];
    for (const Eigen::Vector3d* v : {&t.a, &t.b, &t.c}) n.radius = std::max(n.radius, (*v - n.centroid).norm());
  }
  const int index = static_cast<int>(nodes_.size());
  nodes_.push_back(n);
  if (count <= kLeafSize) {
    nodes_[static_cast<std::size_t>(index)].first = first;
    nodes_[static_cast<std::size_t>(index)].count = count;
    return index;
  }
  // Median split along the longest axis of the triangle centres.
  int axis = 0;
  centre_box.sizes().maxCoeff(&axis);
  const int half = count / 2;
  std::nth_element(order.begin() + first, order.begin() + first + half, order.begin() + first + count,
                   [&](int x, int y) { return centres[static_cast<std::size_t>(x)][axis] < centres[static_cast<std::size_t>(y)][axis]; });
  const int left = build(first, half, centres, order);
  const int right = build(first + half, count - half, centres, order);
  nodes_[static_cast<std::size_t>(index)].left = left;
  nodes_[static_cast<std::size_t>(index)].right = right;
  return index;
}

InsideMethod InsideTester::resolve(InsideMethod method) const {
  if (method != InsideMethod::Automatic) return method;
  return watertight_ ? InsideMethod::RayParity : InsideMethod::WindingNumber;
}

double InsideTester::winding_number(const Eigen::Vector3d& q) const {
  if (nodes_.empty()) return 0;
  double omega = 0;  // total signed solid angle
  std::vector<int> stack{0};
  stack.reserve(64);
  while (!stack.empty()) {
    const Node& n = nodes_[static_cast<std::size_t>(stack.back())];
    stack.pop_back();
    const Eigen::Vector3d r = n.centroid - q;
    const double dist = r.norm();
    if (dist > kFarFactor * n.radius) {
      omega += n.normal.dot(r) / (dist * dist * dist);
    } else if (n.left < 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        // Van Oosterom & Strackee: tan(omega / 2) = a . (b x c) / (|a||b||c| + ...).
        const Triangle& t = tri_[static_cast<std::size_t>(i)];
        const Eigen::Vector3d a = t.a - q, b = t.b - q, c = t.c - q;
        const double la = a.norm(), lb = b.norm(), lc = c.norm();
        const double det = a.dot(b.cross(c));
        const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
        omega += 2 * std::atan2(det, den);
      }
    } else {
      stack.push_back(n.left);
      stack.push_back(n.right);
    }
  }
  return omega / (4 * kPi);
}

bool InsideTester::parity_inside(const Eigen::Vector3d& q) const {
  if (nodes_.empty()) return false;
  const Eigen::Vector2d p(q.x(), q.y());
  int above = 0, below = 0;  // crossings of the rays along +z and -z
  std::vector<int> stack{0};
  stack.reserve(64);
  while (!stack.empty()) {
    const Node& n = nodes_[static_cast<std::size_t>(stack.back())];
    stack.pop_back();
    if (p.x() < n.lo.x() || p.x() > n.hi.x() || p.y() < n.lo.y() || p.y() > n.hi.y()) continue;
    if (n.left >= 0) {
      stack.push_back(n.left);
      stack.push_back(n.right);
      continue;
    }
    for (int i = n.first; i < n.first + n.count; ++i) {
      const Triangle& t = tri_[static_cast<std::size_t>(i)];
      Eigen::Vector2d a = t.a.head<2>(), b = t.b.head<2>(), c = t.c.head<2>();
      const double area = orient(a, b, c);
      if (area == 0) continue;  // seen edge-on: its neighbours count the crossing
      if (area < 0) std::swap(b, c);
      auto owns = [&](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
        const double e = orient(u, v, p);
        return e > 0 || (e == 0 && top_left(u, v));
      };
      if (!owns(a, b) || !owns(b, c) || !owns(c, a)) continue;
      // Height of the triangle's plane above (x, y) of q.
      const Eigen::Vector3d normal = (t.b - t.a).cross(t.c - t.a);
      const double z = t.a.z() + (normal.x() * (t.a.x() - q.x()) + normal.y() * (t.a.y() - q.y())) / normal.z();
      if (z >= q.z())
        ++above;
      else
        ++below;
    }
  }
  return (above % 2 == 1) && (below % 2 == 1);
}

std::vector<std::uint8_t> InsideTester::contains(const float* xyz, std::size_t n, InsideMethod method,
                                                 int threads) const {
  std::vector<std::uint8_t> out(n, 0);
  const bool parity = resolve(method) == InsideMethod::RayParity;
  parallel_for(n, threads, [&](std::size_t i) {
    const Eigen::Vector3d q(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    out[i] = parity ? parity_inside(q) : winding_number(q) > 0.5;
  });
  return out;
}

std::vector<std::uint8_t> InsideTester::contains(const std::vector<Eigen::Vector3f>& points, InsideMethod method,
                                                 int threads) const {
  std::vector<float> xyz;
  xyz.reserve(3 * points.size());
  for (const Eigen::Vector3f& p : points) xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
  return contains(xyz.data(), points.size(), method, threads);
}

}  // namespace rayonet

#include "core/geometry/rasterizer.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "runtime/error.hpp"

namespace rayonet {

namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// Clips a camera-frame triangle to the half-space z >= near (Sutherland-Hodgman against one
// plane): the result is empty, the triangle itself, or a triangle or quad. Returns the count.
int clip_to_near(const std::array<Vector3d, 3>& tri, double near, std::array<Vector3d, 4>& out) {
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const Vector3d& a = tri[i];
    const Vector3d& b = tri[(i + 1) % 3];
    const bool a_in = a.z() >= near, b_in = b.z() >= near;
    if (a_in) out[n++] = a;
    if (a_in != b_in) out[n++] = a + (b - a) * ((near - a.z()) / (b.z() - a.z()));
  }
  return n;
}

// A triangle in sample-grid coordinates (pixel coordinates times the supersampling factor):
// x, y and 1 / z per vertex.
struct ScreenVertex {
  double x, y, inv_z;
};

double edge(const ScreenVertex& a, const ScreenVertex& b, double px, double py) {
  return (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x);
}

// With y pointing down and vertices ordered so that edge() is positive inside, an edge a -> b
// is a top edge when it runs horizontally in +x and a left edge when it runs up (-y). Samples
// exactly on an edge belong to the triangle only for top and left edges.
bool owns_edge(const ScreenVertex& a, const ScreenVertex& b) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  return dy < 0 || (dy == 0 && dx > 0);
}

struct SampleBuffer {
  int width, height;
  std::vector<float> depth;
  std::vector<int> face;  // -1: background
};

// Draws one screen triangle of face `face_id` into the sample buffer with the depth test.
void rasterize(ScreenVertex v0, ScreenVertex v1, ScreenVertex v2, int face_id, SampleBuffer& buf) {
  double area = edge(v0, v1, v2.x, v2.y);
  if (!(std::fabs(area) > 0)) return;  // edge-on (or NaN): covers no sample
  if (area < 0) {
    std::swap(v1, v2);
    area = -area;
  }
  // Sample i has its centre at i + 0.5; clamp before converting, vertices near the near plane
  // can project very far out.
  const auto first = [](double lo, int size) {
    return static_cast<int>(std::ceil(std::clamp(lo - 0.5, -1.0, static_cast<double>(size))));
  };
  const auto last = [](double hi, int size) {
    return static_cast<int>(std::floor(std::clamp(hi - 0.5, -1.0, static_cast<double>(size))));
  };
  const int x0 = std::max(0, first(std::min({v0.x, v1.x, v2.x}), buf.width));
  const int x1 = std::min(buf.width - 1, last(std::max({v0.x, v1.x, v2.x}), buf.width));
  const int y0 = std::max(0, first(std::min({v0.y, v1.y, v2.y}), buf.height));
  const int y1 = std::min(buf.height - 1, last(std::max({v0.y, v1.y, v2.y}), buf.height));
  const bool own0 = owns_edge(v1, v2), own1 = owns_edge(v2, v0), own2 = owns_edge(v0, v1);
  const auto inside = [](double w, bool owned) { return w > 0 || (w == 0 && owned); };

  for (int y = y0; y <= y1; ++y) {
    const double py = y + 0.5;
    for (int x = x0; x <= x1; ++x) {
      const double px = x + 0.5;
      const double w0 = edge(v1, v2, px, py), w1 = edge(v2, v0, px, py), w2 = edge(v0, v1, px, py);
      if (!inside(w0, own0) || !inside(w1, own1) || !inside(w2, own2)) continue;
      const double inv_z = (w0 * v0.inv_z + w1 * v1.inv_z + w2 * v2.inv_z) / area;
      const float z = static_cast<float>(1.0 / inv_z);
      const std::size_t i = static_cast<std::size_t>(y) * buf.width + x;
      if (z < buf.depth[i]) {
        buf.depth[i] = z;
        buf.face[i] = face_id;
      }
    }
  }
}

void check_options(const TriangleMesh& mesh, const Camera& camera, const RenderOptions& o) {
  if (o.supersampling < 1 || o.supersampling > 16)
    throw Error("render_mesh: supersampling " + std::to_string(o.supersampling) + " must be in [1, 16]");
  if (!(o.near > 0)) throw Error("render_mesh: near plane " + std::to_string(o.near) + " must be positive");
  if (!(o.ambient >= 0 && o.ambient <= 1))
    throw Error("render_mesh: ambient " + std::to_string(o.ambient) + " must be in [0, 1]");
  if (!(o.light_direction.norm() > 0)) throw Error("render_mesh: light direction must be non-zero");
  if (camera.width <= 0 || camera.height <= 0)
    throw Error("render_mesh: image size " + std::to_string(camera.width) + " x " + std::to_string(camera.height) +
                " must be positive");
  const int n = static_cast<int>(mesh.vertices.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.faces[f][k] < 0 || mesh.faces[f][k] >= n)
        throw Error("render_mesh: face " + std::to_string(f) + " indexes vertex " + std::to_string(mesh.faces[f][k]) +
                    " of " + std::to_string(n));
}

}  // namespace

Render render_mesh(const TriangleMesh& mesh, const Camera& camera, const RenderOptions& options) {
  check_options(mesh, camera, options);
  const int ss = options.supersampling;
  SampleBuffer buf{camera.width * ss, camera.height * ss, {}, {}};
  const std::size_t samples = static_cast<std::size_t>(buf.width) * buf.height;
  buf.depth.assign(samples, std::numeric_limits<float>::infinity());
  buf.face.assign(samples, -1);

  std::vector<Vector3d> cam(mesh.vertices.size());
  for (std::size_t i = 0; i < cam.size(); ++i) cam[i] = camera.to_camera(mesh.vertices[i].cast<double>());

  const Vector3d light = options.light_direction.cast<double>().normalized();
  std::vector<float> face_intensity(mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const std::array<Vector3d, 3> tri{cam[mesh.faces[f][0]], cam[mesh.faces[f][1]], cam[mesh.faces[f][2]]};
    Vector3d normal = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
    if (!(normal.norm() > 0)) continue;  // degenerate face
    normal.normalize();
    if (normal.dot(-tri[0]) < 0) {  // the camera (origin) sees the back of the face
      if (!options.two_sided) continue;
      normal = -normal;
    }
    const double lambert = std::max(0.0, normal.dot(light));
    face_intensity[f] = static_cast<float>(options.ambient + (1.0 - options.ambient) * lambert);

    std::array<Vector3d, 4> poly;
    const int n = clip_to_near(tri, options.near, poly);
    if (n < 3) continue;
    std::array<ScreenVertex, 4> screen;
    for (int k = 0; k < n; ++k) {
      const Vector2d p = camera.project(poly[k]);
      screen[k] = {p.x() * ss, p.y() * ss, 1.0 / poly[k].z()};
    }
    // The clipped polygon is convex: fan it into triangles.
    for (int k = 1; k + 1 < n; ++k) rasterize(screen[0], screen[k], screen[k + 1], static_cast<int>(f), buf);
  }

  // Resolve: average the samples' colours, keep the nearest depth and the covered fraction.
  Render out;
  out.image = Image(camera.width, camera.height);
  out.depth.assign(static_cast<std::size_t>(camera.width) * camera.height, std::numeric_limits<float>::infinity());
  out.coverage.assign(out.depth.size(), 0.0f);
  const float per_sample = 1.0f / static_cast<float>(ss * ss);
  const Eigen::Matrix3d K_inv = camera.K.inverse();
  // A sample's colour: its face's shading times the albedo, there (the object point back from
  // the sample's pixel position and camera depth) or everywhere the same.
  const auto sample_color = [&](int face, int sx, int sy, float z) -> Eigen::Vector3f {
    if (!options.albedo) return options.color * face_intensity[face];
    const Vector3d pixel((sx + 0.5) / ss, (sy + 0.5) / ss, 1.0);
    const Eigen::Vector3f p = camera.to_object(K_inv * pixel * static_cast<double>(z)).cast<float>();
    return options.albedo(face, p) * face_intensity[face];
  };
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x) {
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      int hits = 0;
      float nearest = std::numeric_limits<float>::infinity();
      for (int j = 0; j < ss; ++j)
        for (int i = 0; i < ss; ++i) {
          const std::size_t s = static_cast<std::size_t>(y * ss + j) * buf.width + (x * ss + i);
          if (buf.face[s] < 0) {
            sum += options.background;
            continue;
          }
          sum += sample_color(buf.face[s], x * ss + i, y * ss + j, buf.depth[s]);
          nearest = std::min(nearest, buf.depth[s]);
          ++hits;
        }
      const std::size_t p = static_cast<std::size_t>(y) * camera.width + x;
      // Untouched pixels get the background exactly (no rounding from the average).
      Eigen::Map<Eigen::Vector3f>(out.image.pixel(x, y)) = hits == 0 ? options.background : Eigen::Vector3f(sum * per_sample);
      out.depth[p] = nearest;
      out.coverage[p] = static_cast<float>(hits) * per_sample;
    }
  return out;
}

}  // namespace rayonet

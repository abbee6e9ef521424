#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/geometry/rasterizer.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::Vector3f;

// The SPEC camera at the origin of the frame the test meshes are built in.
Camera identity_camera() { return Camera::shapenet(Eigen::Matrix3d::Identity(), Vector3d::Zero()); }

// One sample per pixel, at its centre: coverage is exactly the centre-inside test.
RenderOptions single_sample() {
  RenderOptions o;
  o.supersampling = 1;
  return o;
}

// Appends triangle (a, b, c) wound so that its normal points towards `towards`.
void add_triangle(TriangleMesh& m, const Vector3d& a, const Vector3d& b, const Vector3d& c, const Vector3d& towards) {
  const int i = static_cast<int>(m.vertices.size());
  for (const Vector3d& v : {a, b, c}) m.vertices.push_back(v.cast<float>());
  const bool flip = (b - a).cross(c - a).dot(towards - a) < 0;
  m.faces.emplace_back(i, flip ? i + 2 : i + 1, flip ? i + 1 : i + 2);
}

// The quad centre +- half_u * u +- half_v * v, facing `towards`.
void add_quad(TriangleMesh& m, const Vector3d& centre, const Vector3d& u, const Vector3d& v, const Vector3d& towards) {
  const Vector3d p00 = centre - u - v, p10 = centre + u - v, p11 = centre + u + v, p01 = centre - u + v;
  add_triangle(m, p00, p10, p11, towards);
  add_triangle(m, p00, p11, p01, towards);
}

// A square in the plane z = depth, x in [x0, x1], y in [y0, y1], facing the camera.
TriangleMesh square(double depth, double x0, double x1, double y0, double y1) {
  TriangleMesh m;
  add_quad(m, {(x0 + x1) / 2, (y0 + y1) / 2, depth}, {(x1 - x0) / 2, 0, 0}, {0, (y1 - y0) / 2, 0}, Vector3d::Zero());
  return m;
}

// The cube [-h, h]^3 with outward faces.
TriangleMesh cube(double h) {
  TriangleMesh m;
  for (int axis = 0; axis < 3; ++axis)
    for (double side : {-1.0, 1.0}) {
      Vector3d c = Vector3d::Zero(), u = Vector3d::Zero(), v = Vector3d::Zero();
      c[axis] = side * h;
      u[(axis + 1) % 3] = h;
      v[(axis + 2) % 3] = h;
      add_quad(m, c, u, v, 2 * c);
    }
  return m;
}

// Convex hull (counter-clockwise in x-right, y-up terms) by Andrew's monotone chain.
std::vector<Vector2d> convex_hull(std::vector<Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Vector2d& a, const Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  const auto cross = [](const Vector2d& o, const Vector2d& a, const Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  return h;
}

// Signed distance from q to the convex polygon's boundary: positive inside.
double signed_distance(const std::vector<Vector2d>& hull, const Vector2d& q) {
  double inside = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Vector2d a = hull[i], b = hull[(i + 1) % hull.size()];
    const Vector2d d = (b - a).normalized();
    inside = std::min(inside, d.x() * (q.y() - a.y()) - d.y() * (q.x() - a.x()));  // left of a -> b
  }
  return inside;
}

bool all_background(const Render& r) {
  return std::all_of(r.image.rgb.begin(), r.image.rgb.end(), [](float v) { return v == 1.0f; }) &&
         std::all_of(r.coverage.begin(), r.coverage.end(), [](float c) { return c == 0.0f; }) &&
         std::all_of(r.depth.begin(), r.depth.end(), [](float z) { return std::isinf(z); });
}

}  // namespace

TEST(RasterizerTest, SquareCoversExactlyThePixelsWhoseCentresProjectInside) {
  const Camera cam = identity_camera();
  const Render r = render_mesh(square(2.0, -0.5, 0.3, -0.2, 0.45), cam, single_sample());
  ASSERT_EQ(r.image.width, 137);
  ASSERT_EQ(r.image.height, 137);
  const Vector2d lo = cam.project({-0.5, -0.2, 2.0}), hi = cam.project({0.3, 0.45, 2.0});
  int drawn = 0;
  for (int y = 0; y < 137; ++y)
    for (int x = 0; x < 137; ++x) {
      const bool expected = x + 0.5 >= lo.x() && x + 0.5 < hi.x() && y + 0.5 >= lo.y() && y + 0.5 < hi.y();
      ASSERT_EQ(r.covered(x, y), expected) << "pixel " << x << ", " << y;
      drawn += expected;
      if (!expected) {
        EXPECT_EQ(r.image.pixel(x, y)[0], 1.0f);  // white background
        EXPECT_EQ(r.image.pixel(x, y)[2], 1.0f);
      } else {
        EXPECT_NEAR(r.depth[y * 137 + x], 2.0f, 1e-6);
        EXPECT_LT(r.image.pixel(x, y)[0], 0.99f);
      }
    }
  EXPECT_GT(drawn, 1000);
}

TEST(RasterizerTest, RotatedCubeSilhouetteMatchesItsProjectedCorners) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.5, Vector3d::UnitY()) * Eigen::AngleAxisd(-0.35, Vector3d::UnitX()) *
                             Eigen::AngleAxisd(0.2, Vector3d::UnitZ()))
                                .toRotationMatrix();
  const Camera cam = Camera::shapenet(R, Vector3d(0.08, -0.05, 2.2));
  const TriangleMesh mesh = cube(0.4);
  const Render r = render_mesh(mesh, cam, single_sample());

  std::vector<Vector2d> corners;
  for (const Vector3f& v : mesh.vertices) corners.push_back(cam.project(cam.to_camera(v.cast<double>())));
  const std::vector<Vector2d> hull = convex_hull(corners);
  int inside = 0, checked = 0;
  for (int y = 0; y < 137; ++y)
    for (int x = 0; x < 137; ++x) {
      const double d = signed_distance(hull, {x + 0.5, y + 0.5});
      if (std::fabs(d) <= 1.0) continue;  // within 1 px of an edge
      ++checked;
      inside += d > 0;
      ASSERT_EQ(r.covered(x, y), d > 0) << "pixel " << x << ", " << y << " at distance " << d;
    }
  EXPECT_GT(inside, 1500);
  EXPECT_GT(checked, 137 * 137 - 600);
  // Each covered interior pixel sees the cube's nearest surface: where its ray enters the box
  // (slab test in object coordinates; the ray's parameter s is the camera z-depth).
  const Eigen::Matrix3d K_inv = cam.K.inverse();
  const Vector3d origin = -R.transpose() * cam.t;
  double worst = 0;
  for (int y = 0; y < 137; ++y)
    for (int x = 0; x < 137; ++x) {
      if (signed_distance(hull, {x + 0.5, y + 0.5}) <= 1.0) continue;
      const Vector3d dir = R.transpose() * (K_inv * Vector3d(x + 0.5, y + 0.5, 1));
      double entry = -std::numeric_limits<double>::infinity();
      for (int a = 0; a < 3; ++a)
        entry = std::max(entry, std::min((-0.4 - origin[a]) / dir[a], (0.4 - origin[a]) / dir[a]));
      worst = std::max(worst, std::fabs(r.depth[y * 137 + x] - entry) / entry);
    }
  EXPECT_LT(worst, 1e-5);
}

TEST(RasterizerTest, DepthIsPerspectiveCorrectOnATiltedPlane) {
  const Camera cam = identity_camera();
  const Vector3d c(0, 0, 2);
  const Vector3d u = Vector3d(std::cos(1.0), 0, std::sin(1.0)) * 0.7, v(0, 0.6, 0);
  TriangleMesh m;
  add_quad(m, c, u, v, Vector3d::Zero());
  const Render r = render_mesh(m, cam, single_sample());
  const Vector3d n = u.cross(v).normalized();
  const Eigen::Matrix3d K_inv = cam.K.inverse();
  int checked = 0;
  double worst = 0;
  for (int y = 0; y < 137; ++y)
    for (int x = 0; x < 137; ++x) {
      if (!r.covered(x, y)) continue;
      const Vector3d d = K_inv * Vector3d(x + 0.5, y + 0.5, 1);  // d.z = 1: z-depth of the hit
      const double z = n.dot(c) / n.dot(d);
      worst = std::max(worst, std::fabs(r.depth[y * 137 + x] - z) / z);
      ++checked;
    }
  EXPECT_GT(checked, 1000);
  EXPECT_LT(worst, 1e-5);
}

TEST(RasterizerTest, NearerTriangleWinsWhateverTheDrawingOrder) {
  const Camera cam = identity_camera();
  TriangleMesh far = square(3.0, -1.0, 1.0, -1.0, 1.0), near = square(2.0, -0.3, 0.3, -0.3, 0.3);
  // Tilt the far square so the two differ in shade as well as depth.
  for (Vector3f& p : far.vertices) p.z() += 0.5f * p.x();
  TriangleMesh near_first = near, far_first = far;
  for (const auto& [dst, src] : {std::pair{&near_first, &far}, std::pair{&far_first, &near}}) {
    const int base = static_cast<int>(dst->vertices.size());
    dst->vertices.insert(dst->vertices.end(), src->vertices.begin(), src->vertices.end());
    for (const Eigen::Vector3i& f : src->faces) dst->faces.push_back(f + Eigen::Vector3i::Constant(base));
  }
  const Render a = render_mesh(near_first, cam, single_sample());
  const Render b = render_mesh(far_first, cam, single_sample());
  EXPECT_EQ(a.image.rgb, b.image.rgb);
  EXPECT_EQ(a.depth, b.depth);
  EXPECT_NEAR(a.depth[68 * 137 + 68], 2.0f, 1e-6);   // centre: the near square
  const Render far_only = render_mesh(far, cam, single_sample());
  EXPECT_EQ(a.depth[68 * 137 + 20], far_only.depth[68 * 137 + 20]);  // outside it: the far one
  EXPECT_NE(a.image.pixel(68, 68)[0], a.image.pixel(20, 68)[0]);
}

TEST(RasterizerTest, FacesTurnedToTheLightAreBrighter) {
  const Camera cam = identity_camera();
  RenderOptions o = single_sample();
  o.light_direction = {0, 0, -1};  // from the camera
  o.ambient = 0.2f;
  o.color = {0.5f, 0.6f, 0.7f};
  const Render facing = render_mesh(square(2.0, -0.5, 0.5, -0.5, 0.5), cam, o);
  TriangleMesh tilted;  // turned 60 degrees from the light: lambert = 0.5
  add_quad(tilted, {0, 0, 2}, Vector3d(std::cos(M_PI / 3), 0, std::sin(M_PI / 3)) * 0.5, {0, 0.5, 0},
           Vector3d::Zero());
  const Render turned = render_mesh(tilted, cam, o);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(facing.image.pixel(68, 68)[c], o.color[c], 1e-6);
    EXPECT_NEAR(turned.image.pixel(68, 68)[c], o.color[c] * (0.2 + 0.8 * 0.5), 1e-6);
  }
  EXPECT_GT(facing.image.pixel(68, 68)[1], turned.image.pixel(68, 68)[1]);
}

TEST(RasterizerTest, BackFacesAreLitWhenTwoSidedAndCulledOtherwise) {
  const Camera cam = identity_camera();
  TriangleMesh back;  // wound to face away from the camera
  add_quad(back, {0, 0, 2}, {0.5, 0, 0}, {0, 0.5, 0}, {0, 0, 4});
  RenderOptions o = single_sample();
  const Render front = render_mesh(square(2.0, -0.5, 0.5, -0.5, 0.5), cam, o);
  const Render two_sided = render_mesh(back, cam, o);
  EXPECT_EQ(two_sided.image.rgb, front.image.rgb);
  o.two_sided = false;
  EXPECT_TRUE(all_background(render_mesh(back, cam, o)));
}

TEST(RasterizerTest, NothingBehindTheCameraIsDrawn) {
  const Camera cam = identity_camera();
  EXPECT_TRUE(all_background(render_mesh(square(-2.0, -0.5, 0.5, -0.5, 0.5), cam, single_sample())));

  // A floor triangle at y = 0.5 reaching from in front of the camera to behind it: only the
  // part in front may appear, in the lower half of the image, at the floor's depth.
  TriangleMesh floor;
  add_triangle(floor, {-1, 0.5, 3}, {1, 0.5, 3}, {0, 0.5, -3}, Vector3d::Zero());
  const Render r = render_mesh(floor, cam, single_sample());
  int drawn = 0;
  for (int y = 0; y < 137; ++y)
    for (int x = 0; x < 137; ++x) {
      if (!r.covered(x, y)) continue;
      ++drawn;
      ASSERT_GE(y, 69) << "pixel " << x << ", " << y;
      const double z = 0.5 * Camera::kFocalPixels / (y + 0.5 - Camera::kPrincipalPoint);
      EXPECT_NEAR(r.depth[y * 137 + x], z, 1e-5 * z);
    }
  EXPECT_GT(drawn, 500);
  EXPECT_TRUE(r.covered(68, 136));  // the floor right under the camera, clipped at the near plane
}

TEST(RasterizerTest, EdgesThroughPixelCentresBelongToExactlyOneSide) {
  // x = 0 projects to 68.5, the centre of column 68: the square on its right owns it (a left
  // edge), the one on its left does not.
  const Camera cam = identity_camera();
  const Render right = render_mesh(square(2.0, 0.0, 0.5, -0.5, 0.5), cam, single_sample());
  const Render left = render_mesh(square(2.0, -0.5, 0.0, -0.5, 0.5), cam, single_sample());
  EXPECT_TRUE(right.covered(68, 68));
  EXPECT_FALSE(left.covered(68, 68));
  EXPECT_TRUE(left.covered(67, 68));
}

TEST(RasterizerTest, SupersamplingBlendsEdgePixels) {
  const Camera cam = identity_camera();
  RenderOptions o;
  o.supersampling = 2;  // samples at x + 0.25 and x + 0.75: the edge at 68.5 splits column 68
  o.color = {0.2f, 0.4f, 0.6f};
  o.light_direction = {0, 0, -1};
  o.ambient = 0.0f;
  const Render r = render_mesh(square(2.0, 0.0, 0.5, -0.5, 0.5), cam, o);
  EXPECT_FLOAT_EQ(r.coverage[68 * 137 + 68], 0.5f);
  EXPECT_FLOAT_EQ(r.coverage[68 * 137 + 80], 1.0f);
  EXPECT_FLOAT_EQ(r.coverage[68 * 137 + 60], 0.0f);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(r.image.pixel(68, 68)[c], 0.5f * (o.color[c] + 1.0f), 1e-6);
    EXPECT_NEAR(r.image.pixel(80, 68)[c], o.color[c], 1e-6);
  }
}

TEST(RasterizerTest, EmptyMeshGivesTheBackgroundAndBadInputsAreErrors) {
  const Camera cam = identity_camera();
  EXPECT_TRUE(all_background(render_mesh(TriangleMesh{}, cam)));
  RenderOptions o;
  o.supersampling = 0;
  EXPECT_THROW(render_mesh(cube(0.5), cam, o), Error);
  o = {};
  o.near = 0;
  EXPECT_THROW(render_mesh(cube(0.5), cam, o), Error);
  TriangleMesh bad = cube(0.5);
  bad.faces[3][1] = 99;
  EXPECT_THROW(render_mesh(bad, cam), Error);
}

}  // namespace rayonet

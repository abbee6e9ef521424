#include <gtest/gtest.h>

#include <cmath>

#include "core/geometry/frustum.hpp"
#include "core/geometry/marching_cubes.hpp"
#include "runtime/error.hpp"
#include "tests/geometry/mesh_checks.hpp"

namespace rayonet {

namespace {

// probs[(v * S + u) * M + k] = fn(u / (S-1), v / (S-1), k).
template <class Fn>
std::vector<float> make_frustum(int S, int M, Fn fn) {
  std::vector<float> p(static_cast<std::size_t>(S) * S * M);
  for (int v = 0; v < S; ++v)
    for (int u = 0; u < S; ++u)
      for (int k = 0; k < M; ++k)
        p[(static_cast<std::size_t>(v) * S + u) * M + k] = fn(u / float(S - 1), v / float(S - 1), k);
  return p;
}

}  // namespace

TEST(Frustum, HandComputedTwoByTwoCase) {
  // S = 2 rays per side, M = 2 depths {1, 2}, a 3 x 3 grid: gu in {-1, 0, 1}.
  const FrustumDepths d{1.0f, 2.0f};
  std::vector<float> p(2 * 2 * 2);
  const float near[4] = {0.1f, 0.2f, 0.3f, 0.4f}, far[4] = {0.5f, 0.6f, 0.7f, 0.9f};  // ray index v * 2 + u
  for (int r = 0; r < 4; ++r) {
    p[r * 2 + 0] = near[r];
    p[r * 2 + 1] = far[r];
  }
  const ScalarGrid g = frustum_to_grid(p, 2, 2, 3, 3, d);
  ASSERT_EQ(g.nx, 3);
  ASSERT_EQ(g.nz, 2);
  // Near slice (d = 1, d_max / d = 2): u' = (2 gu + 1) / 2 in {-0.5, 0.5, 1.5}; only the
  // centre sees rays, the mean of the four.
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i)
      EXPECT_FLOAT_EQ(g(i, j, 0), i == 1 && j == 1 ? 0.25f : 0.0f) << i << "," << j;
  // Far slice: u' = (gu + 1) / 2 in {0, 0.5, 1}: the rays themselves and their midpoints.
  EXPECT_FLOAT_EQ(g(0, 0, 1), 0.5f);
  EXPECT_FLOAT_EQ(g(2, 0, 1), 0.6f);
  EXPECT_FLOAT_EQ(g(0, 2, 1), 0.7f);
  EXPECT_FLOAT_EQ(g(2, 2, 1), 0.9f);
  EXPECT_FLOAT_EQ(g(1, 0, 1), 0.55f);
  EXPECT_FLOAT_EQ(g(0, 1, 1), 0.6f);
  EXPECT_FLOAT_EQ(g(1, 1, 1), 0.675f);
}

TEST(Frustum, FieldConstantAlongRaysFollowsTheRays) {
  // A linear function of the ray coordinates (bilinear sampling reproduces it exactly),
  // the same at every depth: grid (i, j, k) must read it at the ray through its camera point.
  const int S = 17, M = 9, nx = 21, ny = 13;
  const FrustumDepths d;
  auto fn = [](float u, float v) { return 0.3f + 0.5f * u + 0.2f * v; };
  const ScalarGrid g = frustum_to_grid(make_frustum(S, M, [&](float u, float v, int) { return fn(u, v); }), S, M, nx, ny);
  int inside = 0, outside = 0;
  for (int k = 0; k < M; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const float ratio = d.d_max / d.depth(k, M);
        const float u = ((2.0f * i / (nx - 1) - 1) * ratio + 1) / 2, v = ((2.0f * j / (ny - 1) - 1) * ratio + 1) / 2;
        const bool seen = u >= 0 && u <= 1 && v >= 0 && v <= 1;
        (seen ? inside : outside)++;
        ASSERT_NEAR(g(i, j, k), seen ? fn(u, v) : 0.0f, 1e-5f) << i << "," << j << "," << k;
      }
  EXPECT_GT(inside, 0);
  EXPECT_GT(outside, 0);
  // The far slice covers the whole grid; the near one only its middle.
  EXPECT_GT(g(0, 0, M - 1), 0.0f);
  EXPECT_EQ(g(0, 0, 0), 0.0f);
}

TEST(Frustum, FarSliceOnAMatchingGridIsTheRaySlice) {
  const int S = 8, M = 3;
  const std::vector<float> p = make_frustum(S, M, [](float u, float v, int k) { return std::sin(7 * u + 3 * v + k); });
  const ScalarGrid g = frustum_to_grid(p, S, M, S, S);
  for (int v = 0; v < S; ++v)
    for (int u = 0; u < S; ++u) EXPECT_NEAR(g(u, v, M - 1), p[(v * S + u) * M + M - 1], 1e-6f);
}

TEST(Frustum, RejectsBadShapes) {
  EXPECT_THROW(frustum_to_grid(std::vector<float>(10), 2, 2, 4, 4), Error);
  EXPECT_THROW(frustum_to_grid(std::vector<float>(4), 2, 1, 4, 4), Error);
}

TEST(Frustum, GridPointsLieOnTheRaysTheyAreSampledFrom) {
  // The mapping of marching_cubes.hpp and the resampling agree: the camera point of grid
  // (i, j, k) lies on the ray with 2u' - 1 = gu * d_max / d_k.
  const GridToCamera map{33, 17, 9, {}, 2.1875f};
  for (int k : {0, 4, 8})
    for (int i : {0, 10, 32}) {
      const Eigen::Vector3f p = map(Eigen::Vector3f(float(i), 16.0f, float(k)));
      const float gu = 2.0f * i / 32 - 1, d = map.depths.depth(k, 9);
      EXPECT_NEAR(p.z(), d, 1e-6f);
      EXPECT_NEAR(p.x() / p.z() * map.focal, gu * map.depths.d_max / d, 1e-5f);  // (2u' - 1) of that ray
      EXPECT_NEAR(p.y(), map.depths.d_max / map.focal, 1e-6f);
    }
}

TEST(Frustum, OccupancyToMeshReconstructsACameraSpaceSphere) {
  // The frustum a perfect network would output for a ball of radius 0.3 at depth 1.4.
  const int S = 48, M = 48, n = 64;
  const float f = 2.1875f, r = 0.3f;
  const FrustumDepths d;
  const Eigen::Vector3f centre(0.05f, -0.1f, 1.4f);
  const std::vector<float> p = make_frustum(S, M, [&](float u, float v, int k) {
    const float z = d.depth(k, M);
    const Eigen::Vector3f x((2 * u - 1) / f * z, (2 * v - 1) / f * z, z);
    return 1.0f / (1.0f + std::exp(-((r - (x - centre).norm()) / 0.01f)));
  });
  const TriangleMesh mesh = occupancy_to_mesh(p, S, M, n, 0.2f, d, f);
  EXPECT_TRUE(testing::closed_oriented_manifold(mesh));
  EXPECT_EQ(testing::euler_characteristic(mesh), 2);
  const double r_iso = r + 0.01 * std::log(4.0);  // where the probability crosses 0.2
  const double exact = 4.0 / 3.0 * 3.14159265358979 * r_iso * r_iso * r_iso;
  EXPECT_NEAR(testing::signed_volume(mesh), exact, 0.06 * exact);  // a coarse grid, resampled
  const double cell = (d.d_max - d.d_min) / (M - 1);  // coarsest grid spacing
  for (const Eigen::Vector3f& x : mesh.vertices) ASSERT_NEAR((x - centre).norm(), r, 1.5 * cell) << x.transpose();
}

}  // namespace rayonet

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "core/geometry/marching_cubes.hpp"
#include "runtime/error.hpp"
#include "tests/geometry/mesh_checks.hpp"

namespace rayonet {

namespace {

constexpr double kPi = 3.14159265358979323846;

// r - |p - centre| (positive inside) on an n-cube grid.
ScalarGrid sphere_sdf(int n, double r) {
  ScalarGrid g(n, n, n);
  const double c = (n - 1) / 2.0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        g(i, j, k) = static_cast<float>(r - std::sqrt((i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c)));
  return g;
}

MarchingCubesOptions at_iso(float iso, int threads = 0) {
  MarchingCubesOptions o;
  o.iso = iso;
  o.num_threads = threads;
  return o;
}

}  // namespace

TEST(MarchingCubes, SphereIsClosedOrientedAndHasTheRightVolume) {
  const double r = 14.3;
  const TriangleMesh mesh = marching_cubes(sphere_sdf(40, r), at_iso(0.0f));
  ASSERT_FALSE(mesh.empty());
  EXPECT_TRUE(testing::closed_oriented_manifold(mesh));
  EXPECT_EQ(testing::euler_characteristic(mesh), 2);
  const double exact = 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_NEAR(testing::signed_volume(mesh), exact, 0.02 * exact);
  const Eigen::Vector3f c = Eigen::Vector3f::Constant(19.5f);
  for (const Eigen::Vector3f& p : mesh.vertices) ASSERT_NEAR((p - c).norm(), r, 0.1) << p.transpose();
}

TEST(MarchingCubes, ProbabilityBlobAtTheSpecThreshold) {
  // A sigmoid of the sphere's SDF: surface where the probability crosses 0.2.
  ScalarGrid g = sphere_sdf(24, 8.0);
  for (float& v : g.values) v = 1.0f / (1.0f + std::exp(-v));
  const TriangleMesh mesh = marching_cubes(g);  // default iso 0.2
  EXPECT_TRUE(testing::closed_oriented_manifold(mesh));
  EXPECT_EQ(testing::euler_characteristic(mesh), 2);
  const double r = 8.0 + std::log(4.0);  // sigmoid(x) = 0.2 at x = -log 4
  EXPECT_NEAR(testing::signed_volume(mesh), 4.0 / 3.0 * kPi * r * r * r, 0.03 * 4.0 / 3.0 * kPi * r * r * r);
}

TEST(MarchingCubes, TorusHasGenusOne) {
  const int nx = 48, nz = 20;
  const double R = 14, r = 5;
  ScalarGrid g(nx, nx, nz);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < nx; ++j)
      for (int i = 0; i < nx; ++i) {
        const double x = i - (nx - 1) / 2.0, y = j - (nx - 1) / 2.0, z = k - (nz - 1) / 2.0;
        const double q = std::sqrt(x * x + y * y) - R;
        g(i, j, k) = static_cast<float>(r - std::sqrt(q * q + z * z));
      }
  const TriangleMesh mesh = marching_cubes(g, at_iso(0.0f));
  EXPECT_TRUE(testing::closed_oriented_manifold(mesh));
  EXPECT_EQ(testing::euler_characteristic(mesh), 0);
  const double exact = 2 * kPi * kPi * R * r * r;
  EXPECT_NEAR(testing::signed_volume(mesh), exact, 0.03 * exact);
}

// The key test: noise hits every ambiguous face and cube configuration.
TEST(MarchingCubes, RandomNoiseIsClosedOrientedAndManifold) {
  for (std::uint32_t seed = 1; seed <= 6; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> dist(0.0f, 1.0f);
    ScalarGrid g(17 + seed, 15, 13 + seed % 3);
    for (float& v : g.values) v = dist(rng);
    const TriangleMesh mesh = marching_cubes(g, at_iso(seed % 2 ? 0.5f : 0.2f));
    ASSERT_FALSE(mesh.empty());
    EXPECT_TRUE(testing::closed_oriented_manifold(mesh)) << "seed " << seed;
    EXPECT_EQ(testing::euler_characteristic(mesh) % 2, 0) << "seed " << seed;
    EXPECT_GT(testing::signed_volume(mesh), 0) << "seed " << seed;
  }
}

TEST(MarchingCubes, QuantisedNoiseWithValuesOnTheIsoLevel) {
  // Values exactly at iso count as outside; vertices may coincide but topology must hold.
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> level(0, 2);
  ScalarGrid g(16, 16, 16);
  for (float& v : g.values) v = 0.5f * level(rng);
  const TriangleMesh mesh = marching_cubes(g, at_iso(0.5f));
  EXPECT_TRUE(testing::closed_oriented_manifold(mesh));
}

TEST(MarchingCubes, EveryCubeConfigurationClosesOnItsOwn) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> dist(0.0f, 1.0f);
  for (int inside = 1; inside < 256; ++inside)
    for (int trial = 0; trial < 8; ++trial) {  // random magnitudes flip the face deciders
      ScalarGrid g(2, 2, 2);
      for (int c = 0; c < 8; ++c) g.values[c] = (inside >> c) & 1 ? 1.0f + dist(rng) : -dist(rng);
      const TriangleMesh mesh = marching_cubes(g, at_iso(0.0f));
      ASSERT_TRUE(testing::closed_oriented_manifold(mesh)) << "configuration " << inside;
      ASSERT_GT(testing::signed_volume(mesh), 0) << "configuration " << inside;
    }
}

TEST(MarchingCubes, EmptyAndFullFields) {
  EXPECT_TRUE(marching_cubes(ScalarGrid(8, 8, 8, 0.0f)).empty());
  EXPECT_TRUE(marching_cubes(ScalarGrid(8, 8, 8, 0.0f)).vertices.empty());
  // Everything inside: padding closes a box around the grid, volume about (n-1)^3.
  const TriangleMesh box = marching_cubes(ScalarGrid(8, 6, 5, 1.0f));
  EXPECT_TRUE(testing::closed_oriented_manifold(box));
  EXPECT_EQ(testing::euler_characteristic(box), 2);
  EXPECT_NEAR(testing::signed_volume(box), 7.0 * 5.0 * 4.0, 1e-3);
  // Without padding nothing in the grid crosses.
  MarchingCubesOptions no_pad;
  no_pad.pad = false;
  EXPECT_TRUE(marching_cubes(ScalarGrid(8, 6, 5, 1.0f), no_pad).empty());
  EXPECT_THROW(marching_cubes(ScalarGrid()), Error);
}

TEST(MarchingCubes, DeterministicAndIndependentOfThreadCount) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> dist(0.0f, 1.0f);
  ScalarGrid g(30, 20, 25);
  for (float& v : g.values) v = dist(rng);
  const TriangleMesh ref = marching_cubes(g, at_iso(0.4f, 1));
  for (int threads : {1, 2, 3, 7}) {
    const TriangleMesh mesh = marching_cubes(g, at_iso(0.4f, threads));
    ASSERT_EQ(mesh.vertices.size(), ref.vertices.size()) << threads << " threads";
    ASSERT_EQ(mesh.faces.size(), ref.faces.size()) << threads << " threads";
    for (std::size_t v = 0; v < ref.vertices.size(); ++v) ASSERT_EQ(mesh.vertices[v], ref.vertices[v]);
    for (std::size_t f = 0; f < ref.faces.size(); ++f) ASSERT_EQ(mesh.faces[f], ref.faces[f]);
  }
}

TEST(MarchingCubes, GridCornersMapToTheSpecCameraFrame) {
  const GridToCamera map;  // 256 x 256 x 128, d in [0.63, 2.16], f = 2.1875
  const float half = 2.16f / 2.1875f;
  EXPECT_TRUE(map({0, 0, 0}).isApprox(Eigen::Vector3f(-half, -half, 0.63f), 1e-6f));
  EXPECT_TRUE(map({255, 255, 127}).isApprox(Eigen::Vector3f(half, half, 2.16f), 1e-6f));
  EXPECT_TRUE(map({255, 0, 127}).isApprox(Eigen::Vector3f(half, -half, 2.16f), 1e-6f));
  const Eigen::Vector3f mid = map({127.5f, 127.5f, 63.5f});
  EXPECT_NEAR(mid.x(), 0.0f, 1e-6f);
  EXPECT_NEAR(mid.y(), 0.0f, 1e-6f);
  EXPECT_NEAR(mid.z(), (0.63f + 2.16f) / 2, 1e-6f);
}

}  // namespace rayonet

namespace rayonet {

// Manual timing at the reference resolution (not part of the suite):
//   build/bin/rayonet_tests --gtest_also_run_disabled_tests --gtest_filter='*TimeReferenceGrid*'
TEST(MarchingCubes, DISABLED_TimeReferenceGrid) {
  ScalarGrid g(256, 256, 128);
  for (int k = 0; k < 128; ++k)  // a bumpy blob filling much of the grid
    for (int j = 0; j < 256; ++j)
      for (int i = 0; i < 256; ++i) {
        const float x = (i - 127.5f) / 100, y = (j - 127.5f) / 100, z = (k - 63.5f) / 50;
        const float r = std::sqrt(x * x + y * y + z * z);
        g(i, j, k) = 1.0f / (1.0f + std::exp(20 * (r - 1 - 0.1f * std::sin(9 * x) * std::cos(7 * y))));
      }
  for (int threads : {1, 0}) {
    MarchingCubesOptions o;
    o.num_threads = threads;
    marching_cubes(g, o);  // warm-up (tables, pages)
    const auto t0 = std::chrono::steady_clock::now();
    const TriangleMesh mesh = marching_cubes(g, o);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::printf("256x256x128, %s threads: %.1f ms, %zu vertices, %zu faces\n", threads ? "1" : "all", ms,
                mesh.vertices.size(), mesh.faces.size());
    EXPECT_TRUE(testing::closed_oriented_manifold(mesh));
  }
}

}  // namespace rayonet

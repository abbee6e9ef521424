#include <gtest/gtest.h>

#include <functional>
#include <random>

#include "core/geometry/inside.hpp"
#include "tests/geometry/shapes.hpp"

namespace rayonet {

namespace {

std::vector<Eigen::Vector3f> uniform_points(std::size_t n, std::uint32_t seed, float half = 0.55f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> d(-half, half);
  std::vector<Eigen::Vector3f> p(n);
  for (Eigen::Vector3f& x : p) x = Eigen::Vector3f(d(rng), d(rng), d(rng));
  return p;
}

// Fraction of points outside the band where `truth` is undecided (returns -1 there) on which
// the tester agrees with truth.
double agreement(const InsideTester& tester, InsideMethod method, const std::vector<Eigen::Vector3f>& points,
                 const std::function<int(const Eigen::Vector3f&)>& truth) {
  const std::vector<std::uint8_t> got = tester.contains(points, method);
  std::size_t counted = 0, same = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const int t = truth(points[i]);
    if (t < 0) continue;
    ++counted;
    same += got[i] == t;
  }
  EXPECT_GT(counted, points.size() / 2);
  return static_cast<double>(same) / static_cast<double>(counted);
}

// The icosphere's faces lie within 1 - cos(edge angle) of its radius: a band of 0.01 at level 4.
int sphere_truth(const Eigen::Vector3f& p) {
  const float r = p.norm();
  return r < 0.49f ? 1 : r > 0.501f ? 0 : -1;
}

}  // namespace

TEST(InsideTest, DetectsWatertightness) {
  EXPECT_TRUE(is_watertight(testing::make_cube()));
  EXPECT_TRUE(is_watertight(testing::make_icosphere(2)));
  EXPECT_TRUE(is_watertight(testing::make_torus(0.3f, 0.1f, 16)));
  TriangleMesh open = testing::make_cube();
  open.faces.pop_back();
  EXPECT_FALSE(is_watertight(open));
  TriangleMesh flipped = testing::make_cube();
  flipped.faces[0] = Eigen::Vector3i(flipped.faces[0][0], flipped.faces[0][2], flipped.faces[0][1]);
  EXPECT_FALSE(is_watertight(flipped));
  // Split vertices at the same position (as files store seams) are welded.
  TriangleMesh split = testing::make_cube();
  split.vertices.push_back(split.vertices[0]);
  split.faces[0][0] = 8;
  EXPECT_TRUE(is_watertight(split));
  EXPECT_FALSE(is_watertight(TriangleMesh{}));
}

TEST(InsideTest, SphereMatchesTheAnalyticSphere) {
  const InsideTester tester(testing::make_icosphere(4));
  EXPECT_TRUE(tester.watertight());
  EXPECT_EQ(tester.resolve(InsideMethod::Automatic), InsideMethod::RayParity);
  const std::vector<Eigen::Vector3f> points = uniform_points(20000, 1);
  EXPECT_GT(agreement(tester, InsideMethod::RayParity, points, sphere_truth), 0.999);
  EXPECT_GT(agreement(tester, InsideMethod::WindingNumber, points, sphere_truth), 0.999);
}

TEST(InsideTest, CubeIsExactOnAGridThroughEdgesAndDiagonals) {
  // Grid points with x == y lie on the projections of the diagonals that split the top and
  // bottom squares, and on vertices: the tie rule must count each crossing once.
  const InsideTester tester(testing::make_cube(0.3f));
  std::vector<Eigen::Vector3f> points;
  for (int i = -5; i <= 5; ++i)
    for (int j = -5; j <= 5; ++j)
      for (int k = -5; k <= 5; ++k) points.emplace_back(0.1f * static_cast<float>(i), 0.1f * static_cast<float>(j), 0.1f * static_cast<float>(k) + 0.05f);
  auto truth = [](const Eigen::Vector3f& p) {
    const float m = p.cwiseAbs().maxCoeff();
    return std::abs(m - 0.3f) < 1e-4f ? -1 : m < 0.3f ? 1 : 0;
  };
  EXPECT_EQ(agreement(tester, InsideMethod::RayParity, points, truth), 1.0);
  EXPECT_EQ(agreement(tester, InsideMethod::WindingNumber, points, truth), 1.0);
  const std::vector<Eigen::Vector3f> random = uniform_points(20000, 2, 0.4f);
  EXPECT_EQ(agreement(tester, InsideMethod::RayParity, random, truth), 1.0);
}

TEST(InsideTest, ParityAndWindingAgreeOnAWatertightTorus) {
  const TriangleMesh torus = testing::make_torus(0.3f, 0.12f, 48);
  const InsideTester tester(torus);
  ASSERT_TRUE(tester.watertight());
  // Far nodes count as first-order dipoles: a few percent off, far from the 0.5 threshold.
  EXPECT_NEAR(tester.winding_number(Eigen::Vector3d(0.3, 0, 0)), 1.0, 0.05);
  EXPECT_NEAR(tester.winding_number(Eigen::Vector3d(0, 0, 0)), 0.0, 0.05);
  const std::vector<Eigen::Vector3f> points = uniform_points(20000, 3);
  const std::vector<std::uint8_t> parity = tester.contains(points, InsideMethod::RayParity);
  const std::vector<std::uint8_t> winding = tester.contains(points, InsideMethod::WindingNumber);
  std::size_t same = 0, inside = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    same += parity[i] == winding[i];
    inside += parity[i];
  }
  EXPECT_GT(inside, 500u);
  EXPECT_GT(static_cast<double>(same) / static_cast<double>(points.size()), 0.999);
}

TEST(InsideTest, WindingNumberHandlesAHoleWhereParityFails) {
  TriangleMesh sphere = testing::make_icosphere(4);
  std::vector<Eigen::Vector3i> kept;
  for (const Eigen::Vector3i& f : sphere.faces) {
    const float z = (sphere.vertices[static_cast<std::size_t>(f[0])] + sphere.vertices[static_cast<std::size_t>(f[1])] +
                     sphere.vertices[static_cast<std::size_t>(f[2])]).z() / 3;
    if (z < 0.47f) kept.push_back(f);  // a cap of radius ~0.17 around +z is missing
  }
  ASSERT_LT(kept.size(), sphere.faces.size());
  sphere.faces = kept;
  const InsideTester tester(sphere);
  EXPECT_FALSE(tester.watertight());
  EXPECT_EQ(tester.resolve(InsideMethod::Automatic), InsideMethod::WindingNumber);
  // Points under the hole: the +z ray escapes through it, so parity calls them outside.
  std::vector<Eigen::Vector3f> under;
  for (int i = 0; i < 50; ++i) under.emplace_back(0.01f * static_cast<float>(i % 5), 0.01f * static_cast<float>(i / 10), -0.3f + 0.01f * static_cast<float>(i));
  const std::vector<std::uint8_t> parity = tester.contains(under, InsideMethod::RayParity);
  const std::vector<std::uint8_t> winding = tester.contains(under);
  for (std::size_t i = 0; i < under.size(); ++i) {
    EXPECT_EQ(parity[i], 0) << i;
    EXPECT_EQ(winding[i], 1) << i;
  }
  // Away from the hole, the winding number still matches the sphere.
  const std::vector<Eigen::Vector3f> points = uniform_points(20000, 4);
  auto truth = [](const Eigen::Vector3f& p) { return p.z() > 0.3f ? -1 : sphere_truth(p); };
  EXPECT_GT(agreement(tester, InsideMethod::Automatic, points, truth), 0.999);
}

TEST(InsideTest, ScalesTo20kPointsOnA5kTriangleSphere) {
  const TriangleMesh sphere = testing::make_icosphere(4);
  ASSERT_EQ(sphere.faces.size(), 5120u);
  const InsideTester tester(sphere);
  const std::vector<Eigen::Vector3f> points = uniform_points(20000, 5);
  std::vector<float> xyz;
  for (const Eigen::Vector3f& p : points) xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
  const std::vector<std::uint8_t> flat = tester.contains(xyz.data(), points.size(), InsideMethod::WindingNumber, 2);
  EXPECT_EQ(flat, tester.contains(points, InsideMethod::WindingNumber, 1));  // threads do not change answers
  std::size_t wrong = 0, counted = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const int t = sphere_truth(points[i]);
    if (t < 0) continue;
    ++counted;
    wrong += flat[i] != t;
  }
  EXPECT_LT(static_cast<double>(wrong), 1e-3 * static_cast<double>(counted));
}

TEST(InsideTest, NothingIsInsideAnEmptyMesh) {
  const InsideTester tester{TriangleMesh{}};
  EXPECT_FALSE(tester.watertight());
  EXPECT_EQ(tester.contains(uniform_points(10, 6)), std::vector<std::uint8_t>(10, 0));
}

}  // namespace rayonet

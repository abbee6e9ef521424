#include <gtest/gtest.h>

#include "core/geometry/surface_sample.hpp"
#include "runtime/error.hpp"

namespace rayonet {

// Two triangles of areas 1 (z = 0) and 3 (z = 1) and a zero-area one: samples fall on each in
// proportion to its area (40k draws: sd of the share 0.002, tolerance 0.01), inside it, with its
// unit normal; the same seed gives the same samples.
TEST(SurfaceSample, AreaWeightedOnTheFacesWithTheirNormals) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {0, 0, 1}, {3, 0, 1}, {0, 2, 1}, {5, 5, 5}};
  m.faces = {{0, 1, 2}, {3, 4, 5}, {6, 6, 6}};
  EXPECT_DOUBLE_EQ(surface_area(m), 4.0);
  std::mt19937_64 rng(3);
  const SurfaceSamples s = sample_surface(m, 40000, rng);
  ASSERT_EQ(s.size(), 40000u);
  ASSERT_EQ(s.normals.size(), s.points.size());
  std::size_t upper = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const float x = s.points[3 * i], y = s.points[3 * i + 1], z = s.points[3 * i + 2];
    const bool top = z == 1.0f;
    ASSERT_TRUE(top || z == 0.0f) << i;
    upper += top;
    const float width = top ? 3.0f : 1.0f;  // the triangle x / width + y / 2 <= 1
    EXPECT_GE(x, 0.0f);
    EXPECT_GE(y, 0.0f);
    EXPECT_LE(x / width + y / 2, 1.0f + 1e-5f);
    EXPECT_EQ(s.normals[3 * i], 0.0f);
    EXPECT_EQ(s.normals[3 * i + 1], 0.0f);
    EXPECT_EQ(s.normals[3 * i + 2], 1.0f);
  }
  EXPECT_NEAR(static_cast<double>(upper) / 40000, 0.75, 0.01);

  std::mt19937_64 again(3);
  EXPECT_EQ(sample_surface(m, 40000, again).points, s.points);
}

TEST(SurfaceSample, RejectsAMeshWithoutArea) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  m.faces = {{0, 1, 2}};
  std::mt19937_64 rng(1);
  EXPECT_THROW(sample_surface(m, 10, rng), Error);
  EXPECT_THROW(sample_surface(TriangleMesh{}, 10, rng), Error);
}

}  // namespace rayonet

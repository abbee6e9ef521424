// Evaluation metrics on cases with known answers (icospheres; tolerances derived next to each
// test), the k-d tree against brute force, the empty-mesh convention and the averaging.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/data/random.hpp"
#include "core/eval/metrics.hpp"
#include "core/eval/summary.hpp"
#include "core/geometry/icosphere.hpp"
#include "core/geometry/inside.hpp"
#include "core/geometry/nearest.hpp"
#include "core/geometry/surface_sample.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

constexpr double kPi = 3.14159265358979323846;

TriangleMesh shifted(TriangleMesh m, const Eigen::Vector3f& by) {
  for (Eigen::Vector3f& v : m.vertices) v += by;
  return m;
}

std::vector<float> uniform_points(std::size_t n, std::uint64_t seed, double half = 0.55) {
  std::mt19937_64 rng(seed);
  std::vector<float> xyz(3 * n);
  for (float& x : xyz) x = static_cast<float>(data::uniform(rng, -half, half));
  return xyz;
}

// Ground truth shaped as prepare writes it: uniform points with occupancy inside(p), and 100k
// surface samples of `mesh`.
template <class Inside>
data::EvalGroundTruth truth_of(const TriangleMesh& mesh, std::size_t points, Inside inside) {
  data::EvalGroundTruth t;
  t.points = uniform_points(points, 11);
  for (std::size_t i = 0; i < points; ++i)
    t.occupancy.push_back(inside(Eigen::Vector3d(t.points[3 * i], t.points[3 * i + 1], t.points[3 * i + 2])) ? 1 : 0);
  std::mt19937_64 rng(12);
  SurfaceSamples s = sample_surface(mesh, 100000, rng);
  t.surface_points = std::move(s.points);
  t.surface_normals = std::move(s.normals);
  return t;
}

}  // namespace

// Identical meshes: the inside test is the same function, so IoU is exactly 1. The two point
// sets are independent samples of one surface: for a Poisson process of density
// lambda = N / area the distance from a point to the nearest sample is Rayleigh with mean
// 1 / (2 sqrt(lambda)) and P(d >= tau) = exp(-lambda pi tau^2). With N = 1e5 on a sphere of
// radius 0.4 (area 2.01): mean 0.00224 (5%: the standard error of a mean of 1e5 such
// distances is 0.2%), F-score 1 - 1.5e-7. Neighbours lie on the same or the adjacent face
// (level 4: faces 3.5 degrees apart, cos = 0.998), so NC > 0.995.
TEST(Metrics, IdenticalMeshesScorePerfectly) {
  const TriangleMesh sphere = icosphere(4, 0.4f);
  const InsideTester tester(sphere);
  const data::EvalGroundTruth truth =
      truth_of(sphere, 50000, [&](const Eigen::Vector3d& p) { return tester.parity_inside(p); });
  const Metrics m = compute_metrics(sphere, truth);
  EXPECT_FALSE(m.empty);
  EXPECT_EQ(m.iou, 1.0);
  const double expected = 0.5 * std::sqrt(surface_area(sphere) / 100000);
  EXPECT_NEAR(m.accuracy, expected, 0.05 * expected);
  EXPECT_NEAR(m.completeness, expected, 0.05 * expected);
  EXPECT_NEAR(m.chamfer_l1, expected, 0.05 * expected);
  EXPECT_DOUBLE_EQ(m.chamfer_l1_x10(), 10 * m.chamfer_l1);
  EXPECT_GT(m.normal_consistency, 0.995);
  EXPECT_LE(m.normal_consistency, 1.0 + 1e-12);
  EXPECT_GT(m.fscore, 1 - 1e-4);
  EXPECT_GT(m.precision, 1 - 1e-4);
  EXPECT_GT(m.recall, 1 - 1e-4);
}

// Concentric spheres, prediction r1 = 0.3 inside ground truth r2 = 0.4: every nearest pair is
// nearly radial, at distance |r1 - r2| = 0.1 plus the flat faces' sagitta (level 5: below
// 1e-4) plus the lateral offset to the nearest sample, which adds E[rho^2] / (2 * 0.1) =
// 1 / (2 * 0.1 * pi * lambda) < 1e-4 (lambda >= 5e4 / unit area). Tolerance 1e-3. Normals are
// radial on both: NC > 0.995. IoU = (r1 / r2)^3 (both polyhedra are the same shape scaled, and
// the ground truth is the exact ball; its deficit is below 1e-3 relative), up to the binomial
// noise of ~20k points inside the larger ball (sd 0.0035; tolerance 0.015). Nothing lies within
// tau = 0.01: F-score 0.
TEST(Metrics, ConcentricSpheresChamferIsTheRadiusGap) {
  const float r1 = 0.3f, r2 = 0.4f;
  const data::EvalGroundTruth truth =
      truth_of(icosphere(5, r2), 100000, [&](const Eigen::Vector3d& p) { return p.norm() < r2; });
  const Metrics m = compute_metrics(icosphere(5, r1), truth);
  EXPECT_NEAR(m.accuracy, r2 - r1, 1e-3);
  EXPECT_NEAR(m.completeness, r2 - r1, 1e-3);
  EXPECT_NEAR(m.chamfer_l1, r2 - r1, 1e-3);
  EXPECT_GT(m.normal_consistency, 0.995);
  EXPECT_NEAR(m.iou, std::pow(r1 / r2, 3.0), 0.015);
  EXPECT_EQ(m.fscore, 0.0);
}

// Two balls of radius r with centres d apart intersect in a lens of volume
// pi (4r + d) (2r - d)^2 / 12, so IoU = lens / (2 * ball - lens). r = 0.3, d = 0.2: 0.3500.
// 200k uniform points put ~25k in the union: binomial sd 0.003; tolerance 0.012.
TEST(Metrics, ShiftedSphereIoUMatchesTheLensVolume) {
  const double r = 0.3, d = 0.2;
  const Eigen::Vector3d c_true(-d / 2, 0, 0), c_pred(d / 2, 0, 0);
  const data::EvalGroundTruth truth = truth_of(shifted(icosphere(5, float(r)), c_true.cast<float>()), 200000,
                                     [&](const Eigen::Vector3d& p) { return (p - c_true).norm() < r; });
  const Metrics m = compute_metrics(shifted(icosphere(5, float(r)), c_pred.cast<float>()), truth);
  const double lens = kPi * (4 * r + d) * (2 * r - d) * (2 * r - d) / 12, ball = 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_NEAR(m.iou, lens / (2 * ball - lens), 0.012);
}

// An empty prediction is scored with ONet's constants, whatever the ground truth.
TEST(Metrics, EmptyPredictionScoresTheWorstConstants) {
  const TriangleMesh sphere = icosphere(2, 0.4f);
  const data::EvalGroundTruth truth = truth_of(sphere, 1000, [](const Eigen::Vector3d& p) { return p.norm() < 0.4; });
  TriangleMesh degenerate;  // faces, but no area
  degenerate.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  degenerate.faces = {{0, 1, 2}};
  for (const TriangleMesh& empty : {TriangleMesh{}, degenerate}) {
    const Metrics m = compute_metrics(empty, truth);
    EXPECT_TRUE(m.empty);
    EXPECT_EQ(m.iou, 0.0);
    EXPECT_DOUBLE_EQ(m.chamfer_l1, std::sqrt(3.0));
    EXPECT_DOUBLE_EQ(m.accuracy, std::sqrt(3.0));
    EXPECT_DOUBLE_EQ(m.completeness, std::sqrt(3.0));
    EXPECT_EQ(m.normal_consistency, -1.0);
    EXPECT_EQ(m.fscore, 0.0);
  }
}

TEST(Metrics, RejectsInconsistentGroundTruth) {
  const TriangleMesh sphere = icosphere(1, 0.4f);
  data::EvalGroundTruth t = truth_of(sphere, 100, [](const Eigen::Vector3d&) { return false; });
  data::EvalGroundTruth bad = t;
  bad.occupancy.pop_back();
  EXPECT_THROW(compute_metrics(sphere, bad), Error);
  bad = t;
  bad.surface_normals.clear();
  EXPECT_THROW(compute_metrics(sphere, bad), Error);
  MetricsOptions o;
  o.surface_samples = 0;
  EXPECT_THROW(compute_metrics(sphere, t, o), Error);
}

// Means per category, then over categories: failed objects are counted but not averaged,
// empty ones are averaged with their constants.
TEST(MetricsSummary, AveragesPerCategoryThenAcrossCategories) {
  std::vector<ObjectRecord> records(4);
  records[0].object.category = records[1].object.category = "a";
  records[2].object.category = records[3].object.category = "b";
  records[0].evaluation.metrics.iou = 1.0;
  records[1].evaluation.metrics = empty_prediction_metrics();
  records[2].evaluation.metrics.iou = 0.2;
  records[3].failed = true;
  records[3].evaluation.metrics.iou = 0.9;  // ignored
  const EvalSummary s = summarize(records);
  ASSERT_EQ(s.categories.size(), 2u);
  EXPECT_EQ(s.categories[0].category, "a");
  EXPECT_EQ(s.categories[0].objects, 2);
  EXPECT_EQ(s.categories[0].empty, 1);
  EXPECT_DOUBLE_EQ(s.categories[0].mean.iou, 0.5);
  EXPECT_DOUBLE_EQ(s.categories[0].mean.chamfer_l1, std::sqrt(3.0) / 2);
  EXPECT_EQ(s.categories[1].failed, 1);
  EXPECT_EQ(s.categories[1].evaluated(), 1);
  EXPECT_DOUBLE_EQ(s.categories[1].mean.iou, 0.2);
  EXPECT_EQ(s.overall.objects, 4);
  EXPECT_EQ(s.overall.failed, 1);
  EXPECT_EQ(s.overall.empty, 1);
  EXPECT_EQ(s.averaged_categories, 2);
  EXPECT_DOUBLE_EQ(s.overall.mean.iou, 0.35);  // (0.5 + 0.2) / 2, not (1 + 0 + 0.2) / 3
}

// The k-d tree finds the exact nearest distance for set sizes around its leaf size (10) and
// odd larger ones, with duplicates and queries on data points; threads do not matter.
TEST(MetricsNearestNeighbors, MatchesBruteForce) {
  for (const std::size_t n : {1u, 2u, 9u, 10u, 11u, 257u, 4099u}) {
    std::vector<float> data = uniform_points(n, 100 + n, 0.5);
    if (n > 2) std::copy(data.begin(), data.begin() + 3, data.end() - 3);  // a duplicate point
    std::vector<float> queries = uniform_points(333, 200 + n, 0.7);
    queries.insert(queries.end(), data.begin(), data.begin() + 3 * std::min<std::size_t>(n, 5));
    const NearestNeighbors tree(data);
    EXPECT_EQ(tree.size(), n);
    const NearestResult r = tree.nearest(queries, 3);
    const NearestResult one = tree.nearest(queries, 1);
    ASSERT_EQ(r.index.size(), queries.size() / 3);
    EXPECT_EQ(r.index, one.index);
    EXPECT_EQ(r.distance, one.distance);
    for (std::size_t q = 0; q < queries.size() / 3; ++q) {
      double best = INFINITY;
      for (std::size_t i = 0; i < n; ++i) {
        double s = 0;
        for (std::size_t c = 0; c < 3; ++c) {
          const double diff = queries[3 * q + c] - data[3 * i + c];  // as nanoflann: float difference
          s += diff * diff;
        }
        best = std::min(best, s);
      }
      ASSERT_LT(r.index[q], n);
      EXPECT_DOUBLE_EQ(r.distance[q], std::sqrt(best)) << "n " << n << " query " << q;
      double mine = 0;
      for (std::size_t c = 0; c < 3; ++c) {
        const double diff = queries[3 * q + c] - data[3 * r.index[q] + c];
        mine += diff * diff;
      }
      EXPECT_EQ(mine, best) << "n " << n << " query " << q;
    }
  }
  EXPECT_THROW(NearestNeighbors(std::vector<float>{}), Error);
  EXPECT_THROW(NearestNeighbors(std::vector<float>{1, 2}), Error);
}

}  // namespace rayonet

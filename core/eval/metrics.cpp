#include "core/eval/metrics.hpp"

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <string>

#include "core/geometry/inside.hpp"
#include "core/geometry/nearest.hpp"
#include "core/geometry/surface_sample.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

Eigen::Vector3d unit_at(const std::vector<float>& xyz, std::size_t i) {
  const Eigen::Vector3d v(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  const double n = v.norm();
  return n > 0 ? Eigen::Vector3d(v / n) : Eigen::Vector3d::Zero();
}

// One direction of the point-cloud comparison: from points (with normals) to their nearest
// neighbours in the other cloud.
struct Direction {
  double mean_distance = 0, normal_agreement = 0, within_tau = 0;
};

Direction compare(const std::vector<float>& from_normals, const NearestResult& nearest,
                  const std::vector<float>& to_normals, double tau) {
  const std::size_t n = nearest.distance.size();
  double distance = 0, agreement = 0, within = 0;
  for (std::size_t i = 0; i < n; ++i) {  // in order: the sums do not depend on the thread count
    distance += nearest.distance[i];
    agreement += std::abs(unit_at(from_normals, i).dot(unit_at(to_normals, nearest.index[i])));
    within += nearest.distance[i] < tau ? 1 : 0;
  }
  const double count = static_cast<double>(n);
  return {distance / count, agreement / count, within / count};
}

void check(const data::EvalGroundTruth& t, const MetricsOptions& o) {
  if (t.points.size() % 3 != 0 || t.points.size() / 3 != t.occupancy.size())
    throw Error("metrics: ground truth has " + std::to_string(t.points.size()) + " point coordinates but " +
                std::to_string(t.occupancy.size()) + " occupancies (expected [P, 3] and [P])");
  if (t.points.empty()) throw Error("metrics: ground truth has no evaluation points");
  if (t.surface_points.empty() || t.surface_points.size() % 3 != 0 ||
      t.surface_points.size() != t.surface_normals.size())
    throw Error("metrics: ground-truth surface has " + std::to_string(t.surface_points.size()) + " point and " +
                std::to_string(t.surface_normals.size()) + " normal coordinates (expected [Q, 3] each, Q > 0)");
  if (o.surface_samples < 1) throw Error("metrics: need at least one surface sample");
  if (!(o.fscore_tau > 0)) throw Error("metrics: the F-score threshold must be positive");
}

}  // namespace

const std::vector<MetricField>& metric_fields() {
  static const std::vector<MetricField> fields = {
      {"iou", &Metrics::iou},
      {"accuracy", &Metrics::accuracy},
      {"completeness", &Metrics::completeness},
      {"chamfer_l1", &Metrics::chamfer_l1},
      {"normal_accuracy", &Metrics::normal_accuracy},
      {"normal_completeness", &Metrics::normal_completeness},
      {"normal_consistency", &Metrics::normal_consistency},
      {"precision", &Metrics::precision},
      {"recall", &Metrics::recall},
      {"fscore", &Metrics::fscore},
  };
  return fields;
}

Metrics empty_prediction_metrics() {
  const double sqrt3 = std::sqrt(3.0);
  Metrics m;
  m.empty = true;
  m.iou = 0;
  m.accuracy = m.completeness = m.chamfer_l1 = sqrt3;
  m.normal_accuracy = m.normal_completeness = m.normal_consistency = -1;
  m.precision = m.recall = m.fscore = 0;
  return m;
}

Metrics compute_metrics(const TriangleMesh& prediction, const data::EvalGroundTruth& truth, const MetricsOptions& o) {
  check(truth, o);
  if (!(surface_area(prediction) > 0)) return empty_prediction_metrics();  // also a NaN vertex
  Metrics m;

  const InsideTester tester(prediction);
  const std::size_t P = truth.occupancy.size();
  const std::vector<std::uint8_t> inside = tester.contains(truth.points.data(), P, InsideMethod::Automatic, o.threads);
  std::size_t both = 0, either = 0;
  for (std::size_t i = 0; i < P; ++i) {
    both += inside[i] && truth.occupancy[i];
    either += inside[i] || truth.occupancy[i];
  }
  m.iou = either ? static_cast<double>(both) / static_cast<double>(either) : 0.0;

  std::mt19937_64 rng(o.seed);
  const SurfaceSamples pred = sample_surface(prediction, o.surface_samples, rng);
  const NearestResult to_truth = NearestNeighbors(truth.surface_points).nearest(pred.points, o.threads);
  const NearestResult to_pred = NearestNeighbors(pred.points).nearest(truth.surface_points, o.threads);
  const Direction acc = compare(pred.normals, to_truth, truth.surface_normals, o.fscore_tau);
  const Direction comp = compare(truth.surface_normals, to_pred, pred.normals, o.fscore_tau);

  m.accuracy = acc.mean_distance;
  m.completeness = comp.mean_distance;
  m.chamfer_l1 = 0.5 * (m.accuracy + m.completeness);
  m.normal_accuracy = acc.normal_agreement;
  m.normal_completeness = comp.normal_agreement;
  m.normal_consistency = 0.5 * (m.normal_accuracy + m.normal_completeness);
  m.precision = acc.within_tau;
  m.recall = comp.within_tau;
  m.fscore = m.precision + m.recall > 0 ? 2 * m.precision * m.recall / (m.precision + m.recall) : 0.0;
  return m;
}

}  // namespace rayonet

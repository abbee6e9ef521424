// Mesh quality against ground truth by the ONet protocol (SPEC.md section 4), in the
// normalised object frame:
//  - IoU of the occupancies of the uniform evaluation points: the ground truth's against the
//    inside test of the predicted mesh (InsideTester, Automatic: ray parity for a watertight
//    mesh, the generalised winding number otherwise); 0 when neither has an inside point;
//  - Chamfer-L1: accuracy = mean Euclidean distance from points sampled on the prediction to
//    their nearest ground-truth surface point, completeness = the reverse, Chamfer-L1 = their
//    mean (papers report x10);
//  - normal consistency: the mean of |n_pred . n_gt| over the same nearest-neighbour pairs,
//    both directions, averaged;
//  - F-score at tau: precision = share of predicted points nearer than tau to the ground
//    truth, recall = the reverse, F = 2PR / (P + R) (0 when both are 0); strict "<" as
//    Tatarchenko et al. 2019.
// An empty prediction (no face of positive area) is flagged and scored, never skipped, with
// ONet's constants (im2mesh/eval.py): IoU 0, accuracy = completeness = Chamfer-L1 = sqrt(3)
// (the diagonal of the unit box), normal consistency -1 (below any real value, which is in
// [0, 1]); precision = recall = F-score = 0.
#pragma once

#include <cstdint>
#include <vector>

#include "core/data/dataset.hpp"
#include "core/geometry/mesh.hpp"

namespace rayonet {

struct MetricsOptions {
  int surface_samples = 100000;  // points sampled on the predicted mesh
  double fscore_tau = 0.01;
  std::uint64_t seed = 0;        // for the surface samples
  int threads = 0;               // 0: every hardware thread; results do not depend on it
};

struct Metrics {
  bool empty = false;  // the prediction has no surface: the constants below were used
  double iou = 0;
  double accuracy = 0, completeness = 0, chamfer_l1 = 0;  // raw, in units of the longest box edge
  double normal_accuracy = 0, normal_completeness = 0, normal_consistency = 0;
  double precision = 0, recall = 0, fscore = 0;

  double chamfer_l1_x10() const { return 10 * chamfer_l1; }
};

// Every score of Metrics by name, in report order (means, tables, JSON, CSV).
struct MetricField {
  const char* name;
  double Metrics::*member;
};
const std::vector<MetricField>& metric_fields();

// The scores of an empty prediction (see above).
Metrics empty_prediction_metrics();

// Throws Error when the ground truth is inconsistent (sizes not [P, 3] / [P], no surface
// points) or options are out of range.
Metrics compute_metrics(const TriangleMesh& prediction, const data::EvalGroundTruth& truth,
                        const MetricsOptions& options = {});

}  // namespace rayonet

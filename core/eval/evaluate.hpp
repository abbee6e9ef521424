// One prepared object evaluated (SPEC.md section 4): the image of one view reconstructed
// (core/inference/reconstruct, a mesh in that view's camera frame), taken to the object frame
// with the view's camera (X_obj = R^T (X_cam - t)), scored against the object's ground truth
// (core/data/dataset).
#pragma once

#include <functional>
#include <string>

#include "core/data/dataset.hpp"
#include "core/eval/metrics.hpp"
#include "core/geometry/camera.hpp"
#include "core/inference/reconstruct.hpp"

namespace rayonet {

struct EvalOptions {
  int view = 0;
  ReconstructOptions reconstruct;  // scale 0: the view's camera distance |t| (SPEC 1, s), known here
  MetricsOptions metrics;
};

struct ObjectEvaluation {
  Metrics metrics;
  std::size_t vertices = 0, faces = 0;  // of the reconstruction
  double network_ms = 0, meshing_ms = 0, metrics_ms = 0;
};

// Every vertex taken from the camera frame to the object frame; faces unchanged (a rotation
// keeps their orientation).
TriangleMesh camera_to_object(const TriangleMesh& mesh, const Camera& camera);

// camera_to_object, then normalised = (object - loc) / scale with the ground truth's
// object_to_normalised (identity for our own prepare): the frame the ground truth is in.
TriangleMesh camera_to_ground_truth_frame(const TriangleMesh& mesh, const Camera& camera,
                                          const data::EvalGroundTruth& truth);

// The SPEC camera of view `view` of an object (Error naming its cameras file when it has
// fewer views).
Camera view_camera(const data::DatasetObject& object, const data::ObjectRays& rays, int view);

// A mesh in view `view`'s camera frame scored against the object's ground truth.
Metrics evaluate_camera_mesh(const TriangleMesh& camera_mesh, const data::DatasetObject& object, int view,
                             const MetricsOptions& options = {});

// Reconstructs `image_path` (s = |t| of `camera` unless options set one), takes the mesh to
// the ground truth's frame with `camera` and scores it: the step shared by evaluate_object and
// the ONet layout's evaluation (`rayonet eval --onet`).
ObjectEvaluation evaluate_view(Context& ctx, InferenceNetwork& net, const std::string& image_path, const Camera& camera,
                               const data::EvalGroundTruth& truth, const EvalOptions& options,
                               const std::function<void(std::int64_t, std::int64_t)>& progress = {});

// Reads the ground truth and camera first, then reconstructs the view's image and scores it.
// progress(done, total) is reconstruct's, after each ray batch. Errors name the file.
ObjectEvaluation evaluate_object(Context& ctx, InferenceNetwork& net, const data::DatasetObject& object,
                                 const EvalOptions& options,
                                 const std::function<void(std::int64_t, std::int64_t)>& progress = {});

}  // namespace rayonet

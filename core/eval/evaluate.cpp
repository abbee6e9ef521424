#include "core/eval/evaluate.hpp"

#include <chrono>

#include "core/io/image.hpp"
#include "runtime/error.hpp"

namespace rayonet {

TriangleMesh camera_to_object(const TriangleMesh& mesh, const Camera& camera) {
  TriangleMesh out = mesh;
  for (Eigen::Vector3f& v : out.vertices) v = camera.to_object(v.cast<double>()).cast<float>();
  return out;
}

TriangleMesh camera_to_ground_truth_frame(const TriangleMesh& mesh, const Camera& camera,
                                          const data::EvalGroundTruth& truth) {
  TriangleMesh out = mesh;
  const Eigen::Vector3d loc(truth.object_to_normalised_loc[0], truth.object_to_normalised_loc[1],
                            truth.object_to_normalised_loc[2]);
  const double scale = truth.object_to_normalised_scale;
  for (Eigen::Vector3f& v : out.vertices) v = ((camera.to_object(v.cast<double>()) - loc) / scale).cast<float>();
  return out;
}

Camera view_camera(const data::DatasetObject& object, const data::ObjectRays& rays, int view) {
  if (view < 0 || view >= rays.views)
    throw Error("'" + object.dir + "/cameras.safetensors' has " + std::to_string(rays.views) + " views, no view " +
                std::to_string(view));
  const std::size_t v = static_cast<std::size_t>(view);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j)
      R(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rays.R[9 * v + 3 * i + j];
    t[static_cast<Eigen::Index>(i)] = rays.t[3 * v + i];
  }
  return Camera::shapenet(R, t);
}

Metrics evaluate_camera_mesh(const TriangleMesh& camera_mesh, const data::DatasetObject& object, int view,
                             const MetricsOptions& options) {
  const data::EvalGroundTruth truth = data::load_eval_ground_truth(object);
  const Camera camera = view_camera(object, data::load_object_rays(object), view);
  return compute_metrics(camera_to_ground_truth_frame(camera_mesh, camera, truth), truth, options);
}

ObjectEvaluation evaluate_view(Context& ctx, InferenceNetwork& net, const std::string& image_path, const Camera& camera,
                               const data::EvalGroundTruth& truth, const EvalOptions& options,
                               const std::function<void(std::int64_t, std::int64_t)>& progress) {
  const Image image = read_image(image_path, net.net.config().image_size);
  ReconstructOptions reconstruct_options = options.reconstruct;
  if (reconstruct_options.scale == 0) reconstruct_options.scale = static_cast<float>(camera.scale());
  const Reconstruction r = reconstruct(ctx, net, to_planar_rgb(image), reconstruct_options, progress);

  ObjectEvaluation e;
  e.vertices = r.mesh.vertices.size();
  e.faces = r.mesh.faces.size();
  e.network_ms = r.network_ms;
  e.meshing_ms = r.meshing_ms;
  const auto start = std::chrono::steady_clock::now();
  e.metrics = compute_metrics(camera_to_ground_truth_frame(r.mesh, camera, truth), truth, options.metrics);
  e.metrics_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return e;
}

ObjectEvaluation evaluate_object(Context& ctx, InferenceNetwork& net, const data::DatasetObject& object,
                                 const EvalOptions& options,
                                 const std::function<void(std::int64_t, std::int64_t)>& progress) {
  const data::EvalGroundTruth truth = data::load_eval_ground_truth(object);
  const Camera camera = view_camera(object, data::load_object_rays(object), options.view);
  return evaluate_view(ctx, net, data::view_image_path(object, options.view), camera, truth, options, progress);
}

}  // namespace rayonet

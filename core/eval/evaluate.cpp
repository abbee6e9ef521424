#include "core/eval/evaluate.hpp"

#include <chrono>

#include "core/eval/prepared_object.hpp"
#include "core/io/image.hpp"

namespace rayonet {

TriangleMesh camera_to_object(const TriangleMesh& mesh, const Camera& camera) {
  TriangleMesh out = mesh;
  for (Eigen::Vector3f& v : out.vertices) v = camera.to_object(v.cast<double>()).cast<float>();
  return out;
}

Metrics evaluate_camera_mesh(const TriangleMesh& camera_mesh, const std::string& object_dir, int view,
                             const MetricsOptions& options) {
  const GroundTruth truth = load_ground_truth(object_dir);
  const Camera camera = load_view_camera(object_dir, view);
  return compute_metrics(camera_to_object(camera_mesh, camera), truth, options);
}

ObjectEvaluation evaluate_object(Context& ctx, RayONet& net, const std::string& object_dir, const EvalOptions& options,
                                 const std::function<void(std::int64_t, std::int64_t)>& progress) {
  const GroundTruth truth = load_ground_truth(object_dir);
  const Camera camera = load_view_camera(object_dir, options.view);
  const Image image = read_image(view_image_path(object_dir, options.view), net.config().image_size);

  ReconstructOptions reconstruct_options = options.reconstruct;
  if (reconstruct_options.scale == 0) reconstruct_options.scale = static_cast<float>(camera.scale());
  const Reconstruction r = reconstruct(ctx, net, to_planar_rgb(image), reconstruct_options, progress);

  ObjectEvaluation e;
  e.vertices = r.mesh.vertices.size();
  e.faces = r.mesh.faces.size();
  e.network_ms = r.network_ms;
  e.meshing_ms = r.meshing_ms;
  const auto start = std::chrono::steady_clock::now();
  e.metrics = compute_metrics(camera_to_object(r.mesh, camera), truth, options.metrics);
  e.metrics_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return e;
}

}  // namespace rayonet

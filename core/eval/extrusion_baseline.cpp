#include "core/eval/extrusion_baseline.hpp"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/geometry/marching_cubes.hpp"
#include "core/geometry/mesh_io.hpp"
#include "core/geometry/ray_depth_range.hpp"
#include "runtime/error.hpp"

namespace rayonet {

std::vector<float> extrusion_frustum(const TriangleMesh& object_mesh, const Camera& camera, int S, int M,
                                     const FrustumDepths& depths, ExtrusionDepth range) {
  RayDepthRanges ranges = ray_depth_ranges(object_mesh, camera, S);
  if (range == ExtrusionDepth::object) {
    // The range over the rays that meet the object, given to each of them.
    float near = std::numeric_limits<float>::infinity(), far = -near;
    for (int ray = 0; ray < S * S; ++ray)
      if (ranges.hit(ray)) {
        near = std::min(near, ranges.near[static_cast<std::size_t>(ray)]);
        far = std::max(far, ranges.far[static_cast<std::size_t>(ray)]);
      }
    for (int ray = 0; ray < S * S; ++ray)
      if (ranges.hit(ray)) {
        ranges.near[static_cast<std::size_t>(ray)] = near;
        ranges.far[static_cast<std::size_t>(ray)] = far;
      }
  }
  std::vector<float> probs(static_cast<std::size_t>(S) * static_cast<std::size_t>(S) * static_cast<std::size_t>(M), 0.0f);
  for (int ray = 0; ray < S * S; ++ray) {
    if (!ranges.hit(ray)) continue;
    for (int k = 0; k < M; ++k) {
      const float d = depths.depth(k, M);
      if (d >= ranges.near[static_cast<std::size_t>(ray)] && d <= ranges.far[static_cast<std::size_t>(ray)])
        probs[static_cast<std::size_t>(ray) * static_cast<std::size_t>(M) + static_cast<std::size_t>(k)] = 1.0f;
    }
  }
  return probs;
}

TriangleMesh load_source_mesh(const data::DatasetObject& object) {
  const std::string meta_path = object.dir + "/meta.json";
  std::ifstream in(meta_path);
  if (!in) throw Error("cannot read '" + meta_path + "'");
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw Error("'" + meta_path + "' is not valid JSON: " + e.what());
  }
  const std::string source = meta.is_object() && meta.contains("source") && meta["source"].is_string()
                                 ? meta["source"].get<std::string>()
                                 : std::string();
  if (source.empty())
    throw Error("'" + meta_path + "' names no source mesh; the extrusion baseline needs the object's mesh");
  TriangleMesh mesh = read_mesh(source);  // errors name the file
  normalize_mesh(mesh);                   // as prepare did: the cameras' frame
  return mesh;
}

ObjectEvaluation evaluate_extrusion(const data::DatasetObject& object, const EvalOptions& options, int M,
                                    const FrustumDepths& depths, ExtrusionDepth range) {
  const data::EvalGroundTruth truth = data::load_eval_ground_truth(object);
  const Camera camera = view_camera(object, data::load_object_rays(object), options.view);
  const TriangleMesh source = load_source_mesh(object);
  const ReconstructOptions& ro = options.reconstruct;
  const auto t0 = std::chrono::steady_clock::now();
  const TriangleMesh mesh =
      occupancy_to_mesh(extrusion_frustum(source, camera, ro.resolution, M, depths, range), ro.resolution, M, ro.grid_size,
                        ro.threshold, depths, static_cast<float>(camera.normalized_focal()));
  ObjectEvaluation e;
  e.vertices = mesh.vertices.size();
  e.faces = mesh.faces.size();
  e.meshing_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const auto t1 = std::chrono::steady_clock::now();
  e.metrics = compute_metrics(camera_to_ground_truth_frame(mesh, camera, truth), truth, options.metrics);
  e.metrics_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  return e;
}

}  // namespace rayonet

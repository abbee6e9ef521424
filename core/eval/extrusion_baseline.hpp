// The extrusion baselines of `rayonet eval --baseline`: the input view's silhouette extruded along
// each ray of reconstruct's S x S grid between true depths (an oracle), for comparing a model
// with what the silhouette alone gives.
//  - extrude: between the object's nearest and farthest surface depth, the same range on every
//    ray. It knows how deep the object is and nothing of its shape in depth: the best a method
//    can do that gets the silhouette right and learns nothing about depth (in perspective a
//    face-on box becomes a truncated pyramid, IoU about 0.65). A model has to beat it to show
//    it learned depth.
//  - extrude-per-ray: between the nearest and farthest surface depth on each ray. It knows the
//    front and back surfaces (two depth maps), so it is exact up to meshing for convex shapes
//    and wrong only in the gaps a ray crosses inside the object (between a chair's back and its
//    front legs); an upper bound rather than a bar.
#pragma once

#include <vector>

#include "core/data/dataset.hpp"
#include "core/eval/evaluate.hpp"
#include "core/geometry/frustum.hpp"
#include "core/geometry/mesh.hpp"

namespace rayonet {

enum class ExtrusionDepth {
  object,   // extrude: one depth range, the object's
  per_ray,  // extrude-per-ray: each ray's own range
};

// The baseline's occupancy frustum [S * S rays (v * S + u), M] (frustum.hpp's layout) for the
// mesh `object_mesh` seen by `camera`: 1 on rays that meet the mesh, where depth d_k lies in the
// [near, far] that `range` says, else 0.
std::vector<float> extrusion_frustum(const TriangleMesh& object_mesh, const Camera& camera, int S, int M,
                                     const FrustumDepths& depths, ExtrusionDepth range);

// The source mesh named by the object's meta.json ("source"), normalised as prepare did: the
// frame of its cameras. Error naming meta.json when it names none or the file is gone.
TriangleMesh load_source_mesh(const data::DatasetObject& object);

// View options.view of a prepared object: the extrusion meshed as reconstruct meshes the network's
// frustum (options.reconstruct's resolution, grid and threshold; M samples over `depths`),
// scored like the model's reconstruction on the same evaluation points.
ObjectEvaluation evaluate_extrusion(const data::DatasetObject& object, const EvalOptions& options, int M,
                                    const FrustumDepths& depths, ExtrusionDepth range);

}  // namespace rayonet

// The extrusion baseline of `rayonet eval --baseline extrude`: the input view's silhouette
// extruded, along each ray of reconstruct's S x S grid, between the object's true nearest and
// farthest surface depth on that ray. It knows the depth range exactly (an oracle) and nothing
// about the shape within it: the best a method can do that gets the silhouette right and
// learns nothing about depth. A ray meets a convex object in one interval, so for convex
// shapes (a box, a sphere) it is exact up to the meshing's resolution; it fills every gap a ray
// crosses inside the object's depth range (between a chair's back and its front legs, a
// mug's cavity), which is where a single-view method has to infer depth.
#pragma once

#include <vector>

#include "core/data/dataset.hpp"
#include "core/eval/evaluate.hpp"
#include "core/geometry/frustum.hpp"
#include "core/geometry/mesh.hpp"

namespace rayonet {

// The baseline's occupancy frustum [S * S rays (v * S + u), M] (frustum.hpp's layout) for the
// mesh `object_mesh` seen by `camera`: 1 where depth d_k lies in the ray's [near, far], else 0.
std::vector<float> extrusion_frustum(const TriangleMesh& object_mesh, const Camera& camera, int S, int M,
                                     const FrustumDepths& depths);

// The source mesh named by the object's meta.json ("source"), normalised as prepare did: the
// frame of its cameras. Error naming meta.json when it names none or the file is gone.
TriangleMesh load_source_mesh(const data::DatasetObject& object);

// View options.view of a prepared object: the extrusion meshed as reconstruct meshes the network's
// frustum (options.reconstruct's resolution, grid and threshold; M samples over `depths`),
// scored like the model's reconstruction on the same evaluation points.
ObjectEvaluation evaluate_extrusion(const data::DatasetObject& object, const EvalOptions& options, int M,
                                    const FrustumDepths& depths);

}  // namespace rayonet

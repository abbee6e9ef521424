// Reading and writing triangle meshes through OpenMesh, and the SPEC.md section 4
// normalisation. Every error is an Error that names the file.
#pragma once

#include <Eigen/Core>
#include <string>

#include "core/geometry/mesh.hpp"

namespace rayonet {

// Reads .obj, .off, .ply or .stl (format by extension, case-insensitive). Polygons are
// triangulated as fans; vertex order is the file's (STL vertices are merged by OpenMesh);
// faces that repeat a vertex are dropped. Throws Error naming the file when it cannot be read
// or parsed, has no faces, has a NaN or infinite vertex, indexes a vertex that does not exist,
// or has only zero-area faces.
TriangleMesh read_mesh(const std::string& path);

// Writes .obj, .off (ASCII, 9 significant digits: floats round-trip), .ply (binary
// little-endian) or .glb (glTF 2.0 binary, turned into glTF's y-up frame: core/geometry/glb)
// by extension, atomically (core/io/atomic_file). Throws Error naming the file for an unknown
// extension, an index out of range, or a failed write. In .obj, .off and .ply, triangles that
// would make OpenMesh's half-edge structure non-manifold get their own copies of their
// vertices, so such a mesh reads back with more vertices but the same triangles.
void write_mesh(const std::string& path, const TriangleMesh& mesh);

// normalised = (original - loc) / scale.
struct Normalization {
  Eigen::Vector3f loc = Eigen::Vector3f::Zero();
  float scale = 1.0f;
};

// SPEC.md section 4: moves the centre of the vertices' bounding box to the origin and scales
// its longest edge to 1, in place; returns what it applied. Throws Error for a mesh without
// vertices or with a zero-size box.
Normalization normalize_mesh(TriangleMesh& mesh);

}  // namespace rayonet

// glTF 2.0 binary (.glb, https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html) encoding
// of a triangle mesh: one buffer holding POSITION and NORMAL (float VEC3) and the indices
// (unsigned int), one mesh with one triangle primitive, one node, one scene.
//
// glTF is y-up, right-handed, with +z toward the viewer; rayonet's meshes are in the camera
// frame (x right, y down, z forward). The encoder turns them 180 degrees about x
// (y -> -y, z -> -z): a rotation, so faces stay counter-clockwise seen from outside, and the
// object faces a glTF viewer's default camera as it faced the input camera.
#pragma once

#include <string>

#include "core/geometry/mesh.hpp"

namespace rayonet {

// The .glb file's bytes. NORMAL holds unit per-vertex normals, the area-weighted mean of the
// adjacent faces' normals ((0, 0, 1) in glTF's frame, toward the viewer, for a vertex that no
// face with area touches). A mesh without faces gives a scene with one node and no mesh
// (glTF accessors cannot be empty). Throws Error, prefixed by `where`, for an index out of
// range or a file over glTF binary's 4 GiB limit.
std::string encode_glb(const TriangleMesh& mesh, const std::string& where);

}  // namespace rayonet

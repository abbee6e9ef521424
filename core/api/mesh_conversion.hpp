// Between the public API's plain Mesh (include/rayonet/rayonet.hpp) and the library's
// TriangleMesh: the same vertices and faces in the same order.
#pragma once

#include "core/geometry/mesh.hpp"
#include "rayonet/rayonet.hpp"

namespace rayonet {

Mesh to_public_mesh(const TriangleMesh& mesh);
TriangleMesh to_triangle_mesh(const Mesh& mesh);

}  // namespace rayonet

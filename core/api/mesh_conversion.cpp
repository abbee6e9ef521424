#include "core/api/mesh_conversion.hpp"

namespace rayonet {

Mesh to_public_mesh(const TriangleMesh& mesh) {
  Mesh out;
  out.vertices.reserve(mesh.vertices.size());
  out.faces.reserve(mesh.faces.size());
  for (const auto& v : mesh.vertices) out.vertices.push_back({v.x(), v.y(), v.z()});
  for (const auto& f : mesh.faces) out.faces.push_back({f.x(), f.y(), f.z()});
  return out;
}

TriangleMesh to_triangle_mesh(const Mesh& mesh) {
  TriangleMesh out;
  out.vertices.reserve(mesh.vertices.size());
  out.faces.reserve(mesh.faces.size());
  for (const auto& v : mesh.vertices) out.vertices.emplace_back(v[0], v[1], v[2]);
  for (const auto& f : mesh.faces) out.faces.emplace_back(f[0], f[1], f[2]);
  return out;
}

}  // namespace rayonet

#include "core/geometry/glb.hpp"

#include <Eigen/Geometry>
#include <cstdint>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <vector>

#include "rayonet/version.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

constexpr std::uint32_t kMagic = 0x46546C67;      // "glTF"
constexpr std::uint32_t kJsonChunk = 0x4E4F534A;  // "JSON"
constexpr std::uint32_t kBinChunk = 0x004E4942;   // "BIN\0"
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;
constexpr int kFloat = 5126, kUnsignedInt = 5125;
constexpr int kTriangles = 4;

// Camera frame (x right, y down, z forward) to glTF's (y up, +z toward the viewer).
Eigen::Vector3f to_gltf_frame(const Eigen::Vector3f& v) { return {v.x(), -v.y(), -v.z()}; }

// Area-weighted vertex normals: the sum of the faces' unnormalised cross products (twice
// their areas), normalised.
std::vector<Eigen::Vector3f> vertex_normals(const TriangleMesh& mesh) {
  std::vector<Eigen::Vector3d> sums(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d a = mesh.vertices[static_cast<std::size_t>(f[0])].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[static_cast<std::size_t>(f[1])].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[static_cast<std::size_t>(f[2])].cast<double>();
    const Eigen::Vector3d n = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) sums[static_cast<std::size_t>(f[k])] += n;
  }
  std::vector<Eigen::Vector3f> normals;
  normals.reserve(sums.size());
  for (const Eigen::Vector3d& s : sums)
    normals.push_back(s.norm() > 0 ? s.normalized().cast<float>() : Eigen::Vector3f(0, 0, -1));
  return normals;
}

void append(std::string& out, const void* data, std::size_t bytes) {
  out.append(static_cast<const char*>(data), bytes);
}

void append_u32(std::string& out, std::uint32_t value) {
  const unsigned char le[4] = {static_cast<unsigned char>(value), static_cast<unsigned char>(value >> 8),
                               static_cast<unsigned char>(value >> 16), static_cast<unsigned char>(value >> 24)};
  append(out, le, 4);
}

void append_floats(std::string& out, const std::vector<Eigen::Vector3f>& values) {
  for (const Eigen::Vector3f& v : values)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t bits;
      std::memcpy(&bits, &v[k], 4);
      append_u32(out, bits);
    }
}

std::vector<float> as_vector(const Eigen::Vector3f& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

std::string encode_glb(const TriangleMesh& mesh, const std::string& where) {
  const std::size_t n = mesh.vertices.size();
  for (std::size_t i = 0; i < mesh.faces.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (mesh.faces[i][k] < 0 || static_cast<std::size_t>(mesh.faces[i][k]) >= n)
        throw Error(where + ": face " + std::to_string(i) + " indexes vertex " + std::to_string(mesh.faces[i][k]) +
                    " of " + std::to_string(n));

  nlohmann::json gltf = {{"asset", {{"version", "2.0"}, {"generator", std::string("rayonet ") + RAYONET_VERSION}}},
                         {"scene", 0},
                         {"scenes", {{{"nodes", {0}}}}}};
  std::string bin;
  if (mesh.empty()) {
    gltf["nodes"] = {nlohmann::json::object()};
  } else {
    // Normals are computed in the camera frame and rotated like the positions.
    std::vector<Eigen::Vector3f> positions, normals = vertex_normals(mesh);
    positions.reserve(n);
    Eigen::AlignedBox3f box;
    for (std::size_t i = 0; i < n; ++i) {
      positions.push_back(to_gltf_frame(mesh.vertices[i]));
      normals[i] = to_gltf_frame(normals[i]);
      box.extend(positions.back());
    }
    append_floats(bin, positions);
    append_floats(bin, normals);
    for (const Eigen::Vector3i& f : mesh.faces)
      for (int k = 0; k < 3; ++k) append_u32(bin, static_cast<std::uint32_t>(f[k]));

    const std::size_t vec3_bytes = 12 * n, index_bytes = 12 * mesh.faces.size();
    gltf["nodes"] = {{{"mesh", 0}}};
    gltf["meshes"] = {{{"primitives",
                        {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}, {"indices", 2}, {"mode", kTriangles}}}}}};
    gltf["buffers"] = {{{"byteLength", bin.size()}}};
    gltf["bufferViews"] = {
        {{"buffer", 0}, {"byteOffset", 0}, {"byteLength", vec3_bytes}, {"target", kArrayBuffer}},
        {{"buffer", 0}, {"byteOffset", vec3_bytes}, {"byteLength", vec3_bytes}, {"target", kArrayBuffer}},
        {{"buffer", 0}, {"byteOffset", 2 * vec3_bytes}, {"byteLength", index_bytes}, {"target", kElementArrayBuffer}}};
    gltf["accessors"] = {
        {{"bufferView", 0}, {"componentType", kFloat}, {"count", n}, {"type", "VEC3"},
         {"min", as_vector(box.min())}, {"max", as_vector(box.max())}},
        {{"bufferView", 1}, {"componentType", kFloat}, {"count", n}, {"type", "VEC3"}},
        {{"bufferView", 2}, {"componentType", kUnsignedInt}, {"count", 3 * mesh.faces.size()}, {"type", "SCALAR"}}};
  }

  // Chunks are 4-byte aligned: JSON is padded with spaces; BIN holds 4-byte values only, so
  // it needs none of the spec's zero padding.
  std::string json = gltf.dump();
  json.append((4 - json.size() % 4) % 4, ' ');
  const std::size_t total = 12 + 8 + json.size() + (bin.empty() ? 0 : 8 + bin.size());
  if (total > std::numeric_limits<std::uint32_t>::max())
    throw Error(where + ": " + std::to_string(total) + " bytes, over glTF binary's 4 GiB limit");

  std::string out;
  out.reserve(total);
  append_u32(out, kMagic);
  append_u32(out, 2);
  append_u32(out, static_cast<std::uint32_t>(total));
  append_u32(out, static_cast<std::uint32_t>(json.size()));
  append_u32(out, kJsonChunk);
  out += json;
  if (!bin.empty()) {
    append_u32(out, static_cast<std::uint32_t>(bin.size()));
    append_u32(out, kBinChunk);
    out += bin;
  }
  return out;
}

}  // namespace rayonet

#include "core/eval/prepared_object.hpp"

#include <cstdio>
#include <filesystem>

#include "core/data/prepare.hpp"
#include "core/io/safetensors.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

// The tensor `name` of `file` (read from `path`) with dtype and shape checked; -1 in `shape`
// matches any size.
const HostTensor& tensor(const TensorFile& file, const std::string& path, const std::string& name, DType dtype,
                         const Shape& shape) {
  const HostTensor* t = file.find(name);
  if (!t) throw Error("'" + path + "' has no tensor '" + name + "'");
  bool match = t->dtype == dtype && t->shape.size() == shape.size();
  for (std::size_t d = 0; match && d < shape.size(); ++d) match = shape[d] < 0 || shape[d] == t->shape[d];
  if (!match)
    throw Error("'" + path + "': tensor '" + name + "' is " + dtype_name(t->dtype) + " " + shape_string(t->shape) +
                ", expected " + dtype_name(dtype) + " " + shape_string(shape));
  return *t;
}

std::string file_in(const std::string& object_dir, const char* name) { return (fs::path(object_dir) / name).string(); }

}  // namespace

GroundTruth load_ground_truth(const std::string& object_dir) {
  GroundTruth g;
  const std::string points_path = file_in(object_dir, "points.safetensors");
  const TensorFile points = load_safetensors(points_path);
  g.points = tensor(points, points_path, "points", DType::F32, {-1, 3}).values;
  const std::size_t P = g.points.size() / 3;
  const HostTensor& occ = tensor(points, points_path, "occupancy", DType::U8, {static_cast<std::int64_t>((P + 7) / 8)});
  g.occupancy = data::unpack_bits(occ.bytes, P);

  const std::string surface_path = file_in(object_dir, "surface.safetensors");
  const TensorFile surface = load_safetensors(surface_path);
  g.surface_points = tensor(surface, surface_path, "points", DType::F32, {-1, 3}).values;
  g.surface_normals = tensor(surface, surface_path, "normals", DType::F32, {-1, 3}).values;
  if (g.surface_points.empty() || g.surface_normals.size() != g.surface_points.size())
    throw Error("'" + surface_path + "': " + std::to_string(g.surface_points.size() / 3) + " points and " +
                std::to_string(g.surface_normals.size() / 3) + " normals (expected the same number, at least one)");
  if (P == 0) throw Error("'" + points_path + "' has no points");
  return g;
}

Camera load_view_camera(const std::string& object_dir, int view) {
  const std::string path = file_in(object_dir, "cameras.safetensors");
  const TensorFile file = load_safetensors(path);
  const HostTensor& R = tensor(file, path, "R", DType::F32, {-1, 3, 3});
  const HostTensor& t = tensor(file, path, "t", DType::F32, {R.shape[0], 3});
  if (view < 0 || view >= R.shape[0])
    throw Error("'" + path + "' has " + std::to_string(R.shape[0]) + " views, no view " + std::to_string(view));
  const std::size_t v = static_cast<std::size_t>(view);
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) rotation(i, j) = R.values[9 * v + 3 * static_cast<std::size_t>(i) + static_cast<std::size_t>(j)];
    translation[i] = t.values[3 * v + static_cast<std::size_t>(i)];
  }
  return Camera::shapenet(rotation, translation);
}

std::string view_image_path(const std::string& object_dir, int view) {
  char name[32];
  std::snprintf(name, sizeof name, "%02d.png", view);
  return (fs::path(object_dir) / "images" / name).string();
}

}  // namespace rayonet

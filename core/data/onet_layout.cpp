#include "core/data/onet_layout.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/data/dataset.hpp"
#include "core/data/prepare.hpp"
#include "core/io/npz.hpp"
#include "runtime/error.hpp"

namespace rayonet::data {

namespace fs = std::filesystem;

namespace {

std::string where(const NpzFile& npz, const std::string& name) { return "'" + npz.path() + "' array '" + name + "'"; }

std::string describe(const NpyArray& a) { return a.descr + " " + shape_string(a.shape); }

// A float array of the given shape (a dimension -1 matches any size, shown as N), all values finite.
NpyArray read_floats(const NpzFile& npz, const std::string& name, const Shape& shape) {
  NpyArray a = npz.read(name);
  bool ok = a.is_float() && a.shape.size() == shape.size();
  for (std::size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || a.shape[i] == shape[i];
  if (!ok) {
    std::string expected = "[";
    for (std::size_t i = 0; i < shape.size(); ++i)
      expected += (i ? ", " : "") + (shape[i] < 0 ? std::string("N") : std::to_string(shape[i]));
    throw Error("onet: " + where(npz, name) + " is " + describe(a) + ", expected floats of shape " + expected + "]");
  }
  for (float v : a.values)
    if (!std::isfinite(v)) throw Error("onet: " + where(npz, name) + " holds a non-finite value");
  return a;
}

// N x 3 floats with N >= 1.
NpyArray read_rows3(const NpzFile& npz, const std::string& name) {
  NpyArray a = read_floats(npz, name, {-1, 3});
  if (a.shape[0] < 1) throw Error("onet: " + where(npz, name) + " is empty");
  return a;
}

OnetNormalisation read_normalisation(const NpzFile& npz) {
  OnetNormalisation n;
  const NpyArray loc = read_floats(npz, "loc", {3});
  std::copy(loc.values.begin(), loc.values.end(), n.loc.begin());
  const NpyArray scale = npz.read("scale");
  if (!scale.is_float() || scale.numel() != 1 || scale.shape.size() > 1)
    throw Error("onet: " + where(npz, "scale") + " is " + describe(scale) + ", expected one float");
  n.scale = scale.values[0];
  if (!(n.scale > 0 && std::isfinite(n.scale)))
    throw Error("onet: " + where(npz, "scale") + " is " + std::to_string(n.scale) + ", expected a positive number");
  return n;
}

// camera_mat in pixels; a normalised one (mapping to [-1, 1]^2) is converted.
Eigen::Matrix3d intrinsics_in_pixels(const NpzFile& npz, const std::string& name) {
  const NpyArray a = read_floats(npz, name, {3, 3});
  Eigen::Matrix3d K;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) K(r, c) = a.values[3 * r + c];
  const auto zero = [](double x) { return std::abs(x) <= 1e-6; };
  if (!zero(K(0, 1)) || !zero(K(1, 0)) || !zero(K(2, 0)) || !zero(K(2, 1)) || !zero(K(2, 2) - 1) || !(K(0, 0) > 0) ||
      !(K(1, 1) > 0))
    throw Error("onet: " + where(npz, name) +
                " is not a pinhole intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with positive focal lengths");
  const double w = Camera::kImageSize, h = Camera::kImageSize;
  if (std::abs(K(0, 2)) <= 1e-4 && std::abs(K(1, 2)) <= 1e-4) {
    // Normalised: pixels = [[w/2, 0, w/2], [0, h/2, h/2], [0, 0, 1]] * normalised.
    Eigen::Matrix3d to_pixels;
    to_pixels << w / 2, 0, w / 2, 0, h / 2, h / 2, 0, 0, 1;
    return to_pixels * K;
  }
  if (std::abs(K(0, 2) - w / 2) <= 1e-2 && std::abs(K(1, 2) - h / 2) <= 1e-2) return K;
  char found[96];
  std::snprintf(found, sizeof found, "(%g, %g)", K(0, 2), K(1, 2));
  throw Error("onet: " + where(npz, name) + " has the principal point " + found + ": neither the centre of the " +
              std::to_string(Camera::kImageSize) + "-pixel image (K in pixels) nor 0 (K normalised to [-1, 1])");
}

}  // namespace

std::map<std::string, std::string> read_onet_metadata(const std::string& root) {
  const fs::path path = fs::path(root) / "metadata.yaml";
  std::map<std::string, std::string> names;
  if (!fs::exists(path)) return names;
  std::ifstream in(path);
  if (!in) throw Error("onet: cannot read '" + path.string() + "'");
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw Error("onet: '" + path.string() + "' is not in the JSON form ONet ships (other YAML is not read): " +
                e.what());
  }
  if (!meta.is_object()) throw Error("onet: '" + path.string() + "' is not a map of category ids");
  for (const auto& [id, entry] : meta.items()) {
    if (!entry.is_object() || !entry.contains("name") || !entry["name"].is_string())
      throw Error("onet: '" + path.string() + "': category '" + id + "' has no string 'name'");
    names[id] = entry["name"].get<std::string>();
  }
  return names;
}

OnetSplit list_onet_split(const std::string& root, const std::string& split,
                          const std::vector<std::string>& categories) {
  OnetSplit result;
  for (const std::string& category : split_categories(root, split, categories, "onet", "the ONet layout")) {
    for (const std::string& model : read_split_list((fs::path(root) / category / (split + ".lst")).string())) {
      OnetModel m{category, model, (fs::path(root) / category / model).string()};
      (fs::is_directory(m.dir) ? result.models : result.missing).push_back(std::move(m));
    }
  }
  if (result.models.empty() && result.missing.empty())
    throw Error("onet: the " + split + " split of '" + root + "' lists no models");
  return result;
}

std::vector<Camera> load_onet_cameras(const OnetModel& model) {
  const NpzFile npz((fs::path(model.dir) / "img_choy2016" / "cameras.npz").string());
  int views = 0;
  while (npz.contains("world_mat_" + std::to_string(views))) ++views;
  if (views == 0) throw Error("onet: '" + npz.path() + "' has no world_mat_0");
  std::vector<Camera> cameras;
  for (int i = 0; i < views; ++i) {
    const std::string world = "world_mat_" + std::to_string(i), intrinsics = "camera_mat_" + std::to_string(i);
    if (!npz.contains(intrinsics)) throw Error("onet: '" + npz.path() + "' has " + world + " but no " + intrinsics);
    const NpyArray Rt = read_floats(npz, world, {3, 4});
    Camera c;
    c.K = intrinsics_in_pixels(npz, intrinsics);
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) c.R(r, k) = Rt.values[4 * r + k];
      c.t(r) = Rt.values[4 * r + 3];
    }
    cameras.push_back(c);
  }
  return cameras;
}

std::string onet_image_path(const OnetModel& model, int view) {
  char name[32];
  std::snprintf(name, sizeof name, "img_choy2016/%03d.jpg", view);
  return (fs::path(model.dir) / name).string();
}

Camera onet_camera_in_normalised_frame(const Camera& camera, const OnetNormalisation& normalisation) {
  Camera c = camera;
  const Eigen::Vector3d loc(normalisation.loc[0], normalisation.loc[1], normalisation.loc[2]);
  c.t = (camera.R * loc + camera.t) / normalisation.scale;
  return c;
}

OnetPoints load_onet_points(const OnetModel& model) {
  const NpzFile npz((fs::path(model.dir) / "points.npz").string());
  OnetPoints p;
  NpyArray points = read_rows3(npz, "points");
  const std::int64_t count = points.shape[0];
  const NpyArray packed = npz.read("occupancies");
  if (packed.type != NpyType::U8 || packed.shape != Shape{(count + 7) / 8})
    throw Error("onet: " + where(npz, "occupancies") + " is " + describe(packed) + ", expected |u1 [" +
                std::to_string((count + 7) / 8) + "]: the " + std::to_string(count) + " points' occupancy bit-packed");
  p.points = std::move(points.values);
  p.occupancy = unpack_bits(packed.bytes, static_cast<std::size_t>(count));
  p.normalisation = read_normalisation(npz);
  return p;
}

OnetPointcloud load_onet_pointcloud(const OnetModel& model) {
  const NpzFile npz((fs::path(model.dir) / "pointcloud.npz").string());
  OnetPointcloud c;
  NpyArray points = read_rows3(npz, "points"), normals = read_rows3(npz, "normals");
  if (normals.shape != points.shape)
    throw Error("onet: '" + npz.path() + "' has " + describe(points) + " points but " + describe(normals) + " normals");
  c.points = std::move(points.values);
  c.normals = std::move(normals.values);
  c.normalisation = read_normalisation(npz);
  return c;
}

}  // namespace rayonet::data

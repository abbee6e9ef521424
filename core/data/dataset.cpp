#include "core/data/dataset.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/data/prepare.hpp"
#include "core/io/json_integer.hpp"
#include "core/io/safetensors.hpp"
#include "runtime/error.hpp"

namespace rayonet::data {

namespace fs = std::filesystem;

namespace {

const HostTensor& require(const TensorFile& file, const std::string& path, const std::string& name, DType dtype,
                          const Shape& shape) {
  const HostTensor* t = file.find(name);
  if (!t) throw Error("dataset: '" + path + "' has no tensor '" + name + "'");
  if (t->dtype != dtype || t->shape != shape)
    throw Error("dataset: '" + path + "': tensor '" + name + "' is " + dtype_name(t->dtype) + " " +
                shape_string(t->shape) + ", expected " + dtype_name(dtype) + " " + shape_string(shape));
  return *t;
}

int json_int(const nlohmann::json& meta, const std::string& path, const char* key) {
  if (!meta.contains(key) || !meta[key].is_number_integer())
    throw Error("dataset: '" + path + "' has no integer '" + key + "'");
  return json_integer<int>(meta[key], "dataset: '" + path + "': '" + key + "'");
}

// A count of meta.json (views, rays, samples, points) in [1, kMaxCount]: far above what prepare
// writes (24 views, 5000 rays, 128 samples, 100k points), low enough that sizes computed from
// the counts cannot overflow.
constexpr int kMaxCount = 1 << 24;

int json_count(const nlohmann::json& meta, const std::string& path, const char* key) {
  const int count = json_int(meta, path, key);
  if (count < 1 || count > kMaxCount)
    throw Error("dataset: '" + path + "': '" + key + "' is " + std::to_string(count) + ", not in [1, " +
                std::to_string(kMaxCount) + "]");
  return count;
}

// meta.json of an object, after checking its format version.
nlohmann::json read_meta(const std::string& meta_path) {
  nlohmann::json meta;
  {
    std::ifstream in(meta_path);
    if (!in) throw Error("dataset: cannot read '" + meta_path + "'");
    try {
      meta = nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      throw Error("dataset: '" + meta_path + "' is not valid JSON: " + e.what());
    }
  }
  if (!meta.is_object() || !meta.contains("format_version"))
    throw Error("dataset: '" + meta_path + "' has no format_version (made by an older rayonet? run prepare again)");
  const int version = json_int(meta, meta_path, "format_version");
  if (version != kDatasetFormatVersion)
    throw Error("dataset: '" + meta_path + "' has format version " + std::to_string(version) + ", this rayonet reads " +
                std::to_string(kDatasetFormatVersion));
  return meta;
}

}  // namespace

std::vector<std::string> read_split_list(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("dataset: cannot read split list '" + path + "'");
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) lines.push_back(line);
  }
  return lines;
}

std::vector<std::string> split_categories(const std::string& root, const std::string& split,
                                          const std::vector<std::string>& categories, const std::string& where,
                                          const std::string& kind) {
  if (!fs::is_directory(root)) throw Error(where + ": '" + root + "' is not a folder");
  if (!categories.empty()) return categories;
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(root))
    if (e.is_directory() && fs::exists(e.path() / (split + ".lst"))) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  if (names.empty())
    throw Error(where + ": no category folder of '" + root + "' has a " + split + ".lst (is it " + kind + "?)");
  return names;
}

std::vector<DatasetObject> list_split(const std::string& root, const std::string& split,
                                      const std::vector<std::string>& categories,
                                      std::vector<DatasetObject>* incomplete) {
  std::vector<DatasetObject> objects;
  for (const std::string& category : split_categories(root, split, categories, "dataset", "a prepared dataset")) {
    for (const std::string& model : read_split_list((fs::path(root) / category / (split + ".lst")).string())) {
      DatasetObject o{category, model, (fs::path(root) / category / model).string()};
      if (!fs::exists(fs::path(o.dir) / "done") && incomplete) {
        incomplete->push_back(std::move(o));
        continue;
      }
      if (!fs::exists(fs::path(o.dir) / "done"))
        throw Error("dataset: object " + category + "/" + model + " is listed in " + split + ".lst but '" + o.dir +
                    "/done' is missing (unfinished or deleted; run prepare again)");
      objects.push_back(std::move(o));
    }
  }
  if (objects.empty())
    throw Error("dataset: the " + split + " split of '" + root + "' lists no " +
                (incomplete && !incomplete->empty() ? "finished objects (none has its done marker)" : "objects"));
  return objects;
}

float ObjectRays::scale(int view) const {
  const float* tv = t.data() + 3 * static_cast<std::size_t>(view);
  return std::sqrt(tv[0] * tv[0] + tv[1] * tv[1] + tv[2] * tv[2]);
}

int ObjectRays::occupied(int view, int ray, int k) const {
  const std::size_t row = (static_cast<std::size_t>(view) * rays + ray) * bytes_per_ray();
  return (occupancy[row + k / 8] >> (7 - k % 8)) & 1;
}

ObjectRays load_object_rays(const DatasetObject& object) {
  const std::string meta_path = object.dir + "/meta.json";
  const nlohmann::json meta = read_meta(meta_path);
  ObjectRays o;
  o.views = json_count(meta, meta_path, "views");
  o.rays = json_count(meta, meta_path, "rays_per_view");
  o.samples = json_count(meta, meta_path, "samples_per_ray");
  const std::int64_t V = o.views, T = o.rays;

  const std::string cam_path = object.dir + "/cameras.safetensors";
  const TensorFile cams = load_safetensors(cam_path);
  o.R = require(cams, cam_path, "R", DType::F32, {V, 3, 3}).values;
  o.t = require(cams, cam_path, "t", DType::F32, {V, 3}).values;
  for (float x : o.t)
    if (!std::isfinite(x)) throw Error("dataset: '" + cam_path + "' has a non-finite camera translation");

  const std::string ray_path = object.dir + "/rays.safetensors";
  TensorFile rays = load_safetensors(ray_path);
  o.uv = require(rays, ray_path, "uv", DType::F32, {V, T, 2}).values;
  o.occupancy = require(rays, ray_path, "occupancy", DType::U8, {V, T, o.bytes_per_ray()}).bytes;
  for (float x : o.uv)
    if (!(x >= 0.0f && x <= 1.0f)) throw Error("dataset: '" + ray_path + "' has a ray coordinate outside [0, 1]");
  return o;
}

EvalGroundTruth load_eval_ground_truth(const DatasetObject& object) {
  const std::string meta_path = object.dir + "/meta.json";
  const nlohmann::json meta = read_meta(meta_path);
  const std::int64_t P = json_count(meta, meta_path, "eval_points"), Q = json_count(meta, meta_path, "surface_points");

  EvalGroundTruth g;
  const std::string points_path = object.dir + "/points.safetensors";
  const TensorFile points = load_safetensors(points_path);
  g.points = require(points, points_path, "points", DType::F32, {P, 3}).values;
  g.occupancy = unpack_bits(require(points, points_path, "occupancy", DType::U8, {(P + 7) / 8}).bytes,
                            static_cast<std::size_t>(P));
  const std::string surface_path = object.dir + "/surface.safetensors";
  const TensorFile surface = load_safetensors(surface_path);
  g.surface_points = require(surface, surface_path, "points", DType::F32, {Q, 3}).values;
  g.surface_normals = require(surface, surface_path, "normals", DType::F32, {Q, 3}).values;
  if (meta.contains("object_to_normalised")) {
    const nlohmann::json& f = meta["object_to_normalised"];
    bool ok = f.is_object() && f.contains("loc") && f["loc"].is_array() && f["loc"].size() == 3 &&
              f.contains("scale") && f["scale"].is_number();
    for (std::size_t c = 0; ok && c < 3; ++c) ok = f["loc"][c].is_number();
    if (ok) {
      for (std::size_t c = 0; c < 3; ++c) g.object_to_normalised_loc[c] = f["loc"][c].get<double>();
      g.object_to_normalised_scale = f["scale"].get<double>();
      ok = std::isfinite(g.object_to_normalised_scale) && g.object_to_normalised_scale > 0;
      for (double x : g.object_to_normalised_loc) ok = ok && std::isfinite(x);
    }
    if (!ok)
      throw Error("dataset: '" + meta_path +
                  "': object_to_normalised is not {\"loc\": [3 finite numbers], \"scale\": a positive number}");
  }
  return g;
}

std::string view_image_path(const DatasetObject& object, int view) {
  char name[32];
  std::snprintf(name, sizeof name, "images/%02d.png", view);
  return object.dir + "/" + name;
}

}  // namespace rayonet::data

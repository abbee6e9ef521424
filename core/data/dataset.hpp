// Reading a prepared dataset (docs/DATASET_FORMAT.md, written by core/data/prepare): the
// objects of a split and, per object, its cameras, ray and evaluation ground truth and view
// images. Every
// file is validated on load; a missing or corrupt one is an Error that names it.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/io/image.hpp"

namespace rayonet::data {

// The `format_version` prepare writes into every object's meta.json; the loader accepts
// exactly this one.
constexpr int kDatasetFormatVersion = 1;

struct DatasetObject {
  std::string category, model;
  std::string dir;  // ROOT/<category>/<model>
};

// The model names of a split list (.lst, ours and ONet's): one per line, trailing spaces and
// CRs dropped, empty lines skipped. Error naming the file when it cannot be read.
std::vector<std::string> read_split_list(const std::string& path);

// The categories of a split: the given ones, or else every folder of root that has a
// <split>.lst, sorted. `where` starts the errors ("dataset", "onet"); `kind` names what root
// should be ("a prepared dataset", "the ONet layout").
std::vector<std::string> split_categories(const std::string& root, const std::string& split,
                                          const std::vector<std::string>& categories, const std::string& where,
                                          const std::string& kind);

// The objects of `split` ("train", "val", "test"): the models listed in
// ROOT/<category>/<split>.lst for every category folder (sorted by name), or only the given
// categories. Each listed object must be complete (its `done` marker), else an Error names
// the object and the missing file, unless `incomplete` is given: then such objects go there
// (for a dataset-wide run to report and skip) and the Error is only for an empty result.
// An empty result is an Error.
std::vector<DatasetObject> list_split(const std::string& root, const std::string& split,
                                      const std::vector<std::string>& categories = {},
                                      std::vector<DatasetObject>* incomplete = nullptr);

// One object's views: cameras (X_cam = R X_obj + t) and per view T rays with their packed
// occupancy rows.
struct ObjectRays {
  int views = 0, rays = 0, samples = 0;
  std::vector<float> uv;                // [V, T, 2]
  std::vector<std::uint8_t> occupancy;  // [V, T, bytes_per_ray()], numpy packbits order
  std::vector<float> R, t;              // [V, 3, 3], [V, 3]

  int bytes_per_ray() const { return (samples + 7) / 8; }
  // s = |t| of the view (SPEC 1: the camera-object distance).
  float scale(int view) const;
  // Occupancy of sample k of ray r of view v, 0 or 1.
  int occupied(int view, int ray, int k) const;
};

// Reads meta.json (format version), cameras.safetensors and rays.safetensors of an object and
// checks names, dtypes, shapes and that they agree with each other.
ObjectRays load_object_rays(const DatasetObject& object);

// One object's evaluation ground truth (SPEC.md section 4) in the normalised object frame.
struct EvalGroundTruth {
  std::vector<float> points;            // [P, 3] uniform in [-0.55, 0.55]^3
  std::vector<std::uint8_t> occupancy;  // [P], 1 inside (unpacked)
  std::vector<float> surface_points;    // [Q, 3] area-weighted on the surface
  std::vector<float> surface_normals;   // [Q, 3] unit face normals
  // normalised = (object - loc) / scale, where object is the frame of cameras.safetensors
  // (X_cam = R X_object + t): meta.json's "object_to_normalised", identity when absent (our
  // own prepare's cameras are in the normalised frame; prepare --onet's in ShapeNet's).
  std::array<double, 3> object_to_normalised_loc = {0, 0, 0};
  double object_to_normalised_scale = 1;
};

// Reads meta.json (format version, eval_points P, surface_points Q, optional
// object_to_normalised), points.safetensors and surface.safetensors of an object and checks
// names, dtypes and shapes.
EvalGroundTruth load_eval_ground_truth(const DatasetObject& object);

// ROOT/<category>/<model>/images/NN.png for view NN.
std::string view_image_path(const DatasetObject& object, int view);

}  // namespace rayonet::data

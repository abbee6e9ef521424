// Reading the Occupancy Networks (ONet) preprocessed ShapeNet layout, whose images and cameras
// are 3D-R2N2's renderings (docs/DATASET_FORMAT.md, "ShapeNet (ONet / 3D-R2N2 layout)"):
//
//   ROOT/metadata.yaml                          category id -> {id, name} (optional)
//   ROOT/<category>/{train,val,test}.lst        one model a line
//   ROOT/<category>/<model>/img_choy2016/NNN.jpg views 000.. (137 x 137)
//   ROOT/<category>/<model>/img_choy2016/cameras.npz   camera_mat_i, world_mat_i per view i
//   ROOT/<category>/<model>/points.npz          points, occupancies (packbits), loc, scale
//   ROOT/<category>/<model>/pointcloud.npz      points, normals, loc, scale
//
// Frames: points.npz and pointcloud.npz are in ONet's normalised object frame,
// normalised = (original - loc) / scale (bounding-box centre, longest edge), while world_mat
// takes the original ShapeNet frame to the camera. Every error names the file.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/geometry/camera.hpp"

namespace rayonet::data {

struct OnetModel {
  std::string category, model;
  std::string dir;  // ROOT/<category>/<model>
};

struct OnetSplit {
  std::vector<OnetModel> models;   // listed and present, by category (sorted), then list order
  std::vector<OnetModel> missing;  // listed, but `dir` does not exist: for the caller to report
};

// Category id -> name from ROOT/metadata.yaml; empty when the file is absent. ONet ships it in
// YAML's JSON form ({"02691156": {"id": "02691156", "name": "airplane,aeroplane,plane"}, ...}),
// which is what is read; any other YAML is an Error naming the file.
std::map<std::string, std::string> read_onet_metadata(const std::string& root);

// The models of `split` ("train", "val", "test") listed in ROOT/<category>/<split>.lst, for
// every category folder that has that list (sorted) or only the given categories. A listed
// model without a folder goes to `missing` instead of throwing. An Error when ROOT is not a
// folder, a list cannot be read, or nothing at all is listed.
OnetSplit list_onet_split(const std::string& root, const std::string& split,
                          const std::vector<std::string>& categories = {});

// The cameras of every view from img_choy2016/cameras.npz (views 0..V-1, each with
// camera_mat_i and world_mat_i, float32 or float64). world_mat_i is [R|t], 3 x 4: X_cam =
// R X_original + t in OpenCV axes. camera_mat_i is 3 x 3, either in pixels of the 137 x 137
// image (principal point at the centre, as ONet's fix_K_camera expects) or normalised to
// [-1, 1]^2 (principal point 0); either way the returned K is in pixels, as Camera's is.
std::vector<Camera> load_onet_cameras(const OnetModel& model);

// ROOT/<category>/<model>/img_choy2016/NNN.jpg of view NNN.
std::string onet_image_path(const OnetModel& model, int view);

// normalised = (original - loc) / scale.
struct OnetNormalisation {
  std::array<float, 3> loc = {0, 0, 0};
  float scale = 1;
};

// The camera of `camera` seen from the normalised frame: X_cam = R (scale X + loc) + t,
// divided by scale (a uniform scaling of the scene does not change the image), so
// t' = (R loc + t) / scale and K, R stay. Distances from it are in normalised units. This is
// not the Ray-ONet reference's camera frame, which keeps original units (s = |t| of
// world_mat, ray depths in original units): see core/data/shapenet's camera_to_normalised.
Camera onet_camera_in_normalised_frame(const Camera& camera, const OnetNormalisation& normalisation);

// points.npz: uniform points of the normalised frame and their occupancy.
struct OnetPoints {
  std::vector<float> points;            // [P, 3], float16 or float32 in the file
  std::vector<std::uint8_t> occupancy;  // [P], 1 inside (unpacked from numpy packbits)
  OnetNormalisation normalisation;
};
OnetPoints load_onet_points(const OnetModel& model);

// pointcloud.npz: surface samples of the normalised frame and their normals.
struct OnetPointcloud {
  std::vector<float> points;   // [Q, 3]
  std::vector<float> normals;  // [Q, 3]
  OnetNormalisation normalisation;
};
OnetPointcloud load_onet_pointcloud(const OnetModel& model);

}  // namespace rayonet::data

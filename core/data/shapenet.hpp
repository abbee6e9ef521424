// ShapeNet for the paper's protocol (docs/DATASET_FORMAT.md, "ShapeNet"): 3D-R2N2's camera
// metadata, the Ray-ONet reference's camera-space conventions on ONet's preprocessed layout
// (core/data/onet_layout), and `rayonet prepare --onet`, which turns an ONet tree plus the
// ShapeNet v1 meshes into our own dataset format (format_version 1) so that `train` and
// `eval --data` read it unchanged.
//
// Frames, as the Ray-ONet reference (and ONet's fix_Rt_camera) uses them:
//   original   ShapeNet v1 model.obj coordinates; world_mat = [R|t]: X_cam = R X_original + t
//   camera     OpenCV axes, in *original* units: the ray samples' z-depths [0.63, 2.16] and
//              s = |t| are in these units
//   normalised ONet's points.npz / pointcloud.npz frame, (X_original - loc) / scale
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/data/dataset.hpp"
#include "core/data/onet_layout.hpp"
#include "core/data/prepare.hpp"
#include "core/geometry/camera.hpp"
#include "core/geometry/rays.hpp"

namespace rayonet::data {

// The 13 ShapeNet classes of the papers' tables, in their column order (airplane ... vessel).
struct ShapeNetClass {
  const char* synset;
  const char* name;
};
const std::vector<ShapeNetClass>& shapenet_classes();
// The table name of a category folder: the class name for one of the 13 synsets, else
// `metadata`'s first name (before a comma) when it has the id, else the id itself.
std::string shapenet_category_name(const std::string& category, const std::map<std::string, std::string>& metadata = {});
// Position in the papers' order: 0..12 for the 13 classes, 13 for any other category.
int shapenet_category_rank(const std::string& category);

// 3D-R2N2's Blender camera for one line of rendering_metadata.txt (azimuth and elevation in
// degrees, distance ratio; the camera is at 1.75 x the ratio from the origin), converted to the
// ShapeNet v1 frame exactly as ONet's cameras.npz (Blender's OBJ import turns (x, y, z) into
// (x, -z, y)): K of the 35 mm lens on the 32 mm sensor (149.84375 px, centre 68.5), R, t with
// X_cam = R X_original + t. Azimuth 0, elevation 0 puts the camera on the +x axis at
// (1.75 ratio, 0, 0) looking at the origin, object +y up in the image; azimuth 90 on +z;
// positive elevation looks down from above.
Camera camera_from_choy_viewpoint(double azimuth_deg, double elevation_deg, double distance_ratio);

// One camera per line of a 3D-R2N2 rendering_metadata.txt ("azimuth elevation in-plane
// distance_ratio fov", view NN = line NN). The in-plane rotation must be 0 (3D-R2N2 renders
// with none; ONet's conversion ignores it, so a non-zero one would give a wrong camera); the
// field of view (25: the lens's half angle, rounded) is checked to be positive but K is the
// lens's, as ONet's. Errors name the file and line.
std::vector<Camera> load_choy_rendering_metadata(const std::string& path);

// (azimuth deg in [0, 360), elevation deg, distance) of the camera centre -R^T t in the
// convention of camera_from_viewpoint (azimuth 0 on +z, 90 on +x, +y up).
Eigen::Vector3d viewpoint_of(const Camera& camera);

// normalised = (R^T (X_cam - t) - loc) / scale: a camera-frame point of `camera` (original
// units) in the normalised frame. The inverse is X_cam = R (scale X + loc) + t.
Eigen::Vector3d camera_to_normalised(const Camera& camera, const OnetNormalisation& n, const Eigen::Vector3d& x_cam);

// ray_sample_points of `camera` (SPEC 2 rays, z-depths in original units) taken to the
// normalised frame: [T, M, 3] as there.
std::vector<float> onet_ray_sample_points(const Camera& camera, const OnetNormalisation& n,
                                          const std::vector<Eigen::Vector2d>& uv, const RaySampling& sampling = {});

// The ShapeNet v1 mesh of a model: MESHES/<category>/<model>/model.obj.
std::string shapenet_mesh_path(const std::string& meshes_root, const OnetModel& model);

// Where prepare --onet takes images and cameras from: ONet's img_choy2016 (NNN.jpg and
// cameras.npz), or, when `renderings` is set, 3D-R2N2's ShapeNetRendering tree
// (RENDERINGS/<category>/<model>/rendering/NN.png and rendering_metadata.txt).
struct OnetPrepareOptions {
  std::string meshes;      // ShapeNet v1 root (required)
  std::string renderings;  // 3D-R2N2 ShapeNetRendering root; empty: img_choy2016
  int rays = 5000;         // per view
  std::uint64_t seed = 0;  // ray (u, v)
  int threads = 0;         // 0: every hardware thread
};

// The cameras and image paths of every view of a model from the source options name; Error
// naming the file when the cameras cannot be read or a view's image is missing.
struct OnetViews {
  std::vector<Camera> cameras;
  std::vector<std::string> images;
};
OnetViews load_onet_views(const OnetModel& model, const std::string& renderings = "");

// One ONet model in our format, in out_dir: images/NN.png from the views, cameras.safetensors
// with K, R, t of the original frame (as the files hold them: s = |t| as the reference),
// rays.safetensors with options.rays random (u, v) per view and the 128 samples' occupancy
// from the generalised winding number of the ShapeNet mesh normalised by points.npz's loc and
// scale (ShapeNet meshes are not watertight), points.safetensors from points.npz,
// surface.safetensors from pointcloud.npz, meta.json with "object_to_normalised" {loc, scale}
// (eval takes the camera-frame mesh through R^T (X - t), then that), then `done`.
void prepare_onet_object(const OnetModel& model, const std::string& out_dir, const OnetPrepareOptions& options,
                         std::uint64_t seed, int threads = 1);

// Every model listed in ROOT/<category>/{train,val,test}.lst -> OUT/<category>/<model>/,
// skipping those with `done` (resumable). A model that is listed but absent, whose mesh,
// cameras, images or .npz files are missing or corrupt is reported through on_result (status
// Failed, the error names the file) and the others go on. OUT/<category>/<split>.lst are
// ONet's lists with only the finished models. Error when ROOT lists no models.
PrepareSummary prepare_onet_dataset(const std::string& onet_root, const std::string& out_dir,
                                    const OnetPrepareOptions& options,
                                    const std::function<void(const ObjectResult&, int done, int total)>& on_result = {});

// One ONet model's evaluation ground truth (points.npz, pointcloud.npz) with
// object_to_normalised set from points.npz, whose loc/scale pointcloud.npz must repeat.
EvalGroundTruth load_onet_ground_truth(const OnetModel& model);

}  // namespace rayonet::data

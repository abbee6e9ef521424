#include "core/data/shapenet.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <tuple>

#include "core/data/random.hpp"
#include "core/geometry/inside.hpp"
#include "core/geometry/mesh_io.hpp"
#include "core/io/atomic_file.hpp"
#include "core/io/image.hpp"
#include "core/io/safetensors.hpp"
#include "rayonet/version.hpp"
#include "runtime/error.hpp"

namespace rayonet::data {

namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kChoyMaxCameraDistance = 1.75;  // 3D-R2N2: camera at distance_ratio * 1.75
const char* const kSplits[] = {"train", "val", "test"};

void write_text(const std::string& path, const std::string& text) {
  write_file_atomically(path, [&](std::ostream& out) { out << text; });
}

std::string join_floats(const std::array<float, 3>& v) {
  char s[96];
  std::snprintf(s, sizeof s, "(%g, %g, %g)", v[0], v[1], v[2]);
  return s;
}

}  // namespace

const std::vector<ShapeNetClass>& shapenet_classes() {
  static const std::vector<ShapeNetClass> classes = {
      {"02691156", "airplane"}, {"02828884", "bench"},  {"02933112", "cabinet"},     {"02958343", "car"},
      {"03001627", "chair"},    {"03211117", "display"}, {"03636649", "lamp"},       {"03691459", "loudspeaker"},
      {"04090263", "rifle"},    {"04256520", "sofa"},    {"04379243", "table"},      {"04401088", "telephone"},
      {"04530566", "vessel"}};
  return classes;
}

int shapenet_category_rank(const std::string& category) {
  const auto& classes = shapenet_classes();
  for (std::size_t i = 0; i < classes.size(); ++i)
    if (category == classes[i].synset) return static_cast<int>(i);
  return static_cast<int>(classes.size());
}

std::string shapenet_category_name(const std::string& category, const std::map<std::string, std::string>& metadata) {
  const int rank = shapenet_category_rank(category);
  if (rank < static_cast<int>(shapenet_classes().size())) return shapenet_classes()[static_cast<std::size_t>(rank)].name;
  const auto it = metadata.find(category);
  if (it == metadata.end() || it->second.empty()) return category;
  return it->second.substr(0, it->second.find(','));
}

Camera camera_from_choy_viewpoint(double azimuth_deg, double elevation_deg, double distance_ratio) {
  // 3D-R2N2's Blender rig: the camera sits on the rig's +x axis, the rig turned by -azimuth
  // about Blender's z (up) and -elevation about its y; Blender's camera looks down its -z
  // with +y up, hence the flip to OpenCV axes; CAM_ROT is Blender's camera rotation as the
  // renders stored it (float noise included, as in ONet's cameras.npz).
  const double a = -azimuth_deg * kPi / 180, e = -elevation_deg * kPi / 180;
  const double sa = std::sin(a), ca = std::cos(a), se = std::sin(e), ce = std::cos(e);
  Eigen::Matrix3d rig;
  rig << ca * ce, -sa, ca * se, sa * ce, ca, sa * se, -se, 0, ce;
  const Eigen::Matrix3d world_to_rig = rig.transpose();
  Eigen::Matrix3d cam_rot;
  cam_rot << 1.910685676922942e-15, 4.371138828673793e-08, 1.0, 1.0, -4.371138828673793e-08, -0.0,
      4.371138828673793e-08, 1.0, -4.371138828673793e-08;
  const Eigen::Matrix3d rig_to_camera = cam_rot.transpose();
  const Eigen::Vector3d location(distance_ratio * kChoyMaxCameraDistance, 0, 0);
  const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, -1).asDiagonal();
  const Eigen::Matrix3d R_blender = flip * rig_to_camera * world_to_rig;
  const Eigen::Vector3d t = flip * (-(rig_to_camera * location));
  // Blender's OBJ import: ShapeNet (x, y, z) -> Blender (x, -z, y).
  Eigen::Matrix3d obj_to_blender;
  obj_to_blender << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return Camera::shapenet(R_blender * obj_to_blender, t);
}

std::vector<Camera> load_choy_rendering_metadata(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("shapenet: cannot read '" + path + "'");
  std::vector<Camera> cameras;
  int number = 0;
  for (std::string line; std::getline(in, line);) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream fields(line);
    std::vector<double> v;
    std::string word;
    while (fields >> word) {
      char* end = nullptr;
      const double x = std::strtod(word.c_str(), &end);
      if (end == word.c_str() || *end != '\0' || !std::isfinite(x))
        throw Error("shapenet: '" + path + "' line " + std::to_string(number) + ": '" + word + "' is not a number");
      v.push_back(x);
    }
    const std::string at = "shapenet: '" + path + "' line " + std::to_string(number) + ": ";
    if (v.size() != 5)
      throw Error(at + "expected 5 numbers (azimuth elevation in-plane distance_ratio fov), found " +
                  std::to_string(v.size()));
    if (v[2] != 0)
      throw Error(at + "in-plane rotation " + std::to_string(v[2]) + " is not 0 (3D-R2N2 renders without one; ONet's cameras ignore it)");
    if (!(v[3] > 0)) throw Error(at + "distance ratio must be positive");
    if (!(v[4] > 0 && v[4] < 180)) throw Error(at + "field of view must be in (0, 180) degrees");
    cameras.push_back(camera_from_choy_viewpoint(v[0], v[1], v[3]));
  }
  if (cameras.empty()) throw Error("shapenet: '" + path + "' holds no views");
  return cameras;
}

Eigen::Vector3d viewpoint_of(const Camera& camera) {
  const Eigen::Vector3d c = -(camera.R.transpose() * camera.t);
  const double distance = c.norm();
  if (!(distance > 0)) return {0, 0, 0};
  double azimuth = std::atan2(c.x(), c.z()) * 180 / kPi;
  if (azimuth < 0) azimuth += 360;
  return {azimuth, std::asin(std::clamp(c.y() / distance, -1.0, 1.0)) * 180 / kPi, distance};
}

Eigen::Vector3d camera_to_normalised(const Camera& camera, const OnetNormalisation& n, const Eigen::Vector3d& x_cam) {
  const Eigen::Vector3d loc(n.loc[0], n.loc[1], n.loc[2]);
  return (camera.to_object(x_cam) - loc) / n.scale;
}

std::vector<float> onet_ray_sample_points(const Camera& camera, const OnetNormalisation& n,
                                          const std::vector<Eigen::Vector2d>& uv, const RaySampling& sampling) {
  std::vector<float> xyz = ray_sample_points(camera, uv, sampling, Frame::Camera);
  for (std::size_t i = 0; i < xyz.size(); i += 3) {
    const Eigen::Vector3d p = camera_to_normalised(camera, n, {xyz[i], xyz[i + 1], xyz[i + 2]});
    for (int c = 0; c < 3; ++c) xyz[i + static_cast<std::size_t>(c)] = static_cast<float>(p[c]);
  }
  return xyz;
}

std::string shapenet_mesh_path(const std::string& meshes_root, const OnetModel& model) {
  return (fs::path(meshes_root) / model.category / model.model / "model.obj").string();
}

OnetViews load_onet_views(const OnetModel& model, const std::string& renderings) {
  OnetViews v;
  if (renderings.empty()) {
    v.cameras = load_onet_cameras(model);
    for (std::size_t i = 0; i < v.cameras.size(); ++i) v.images.push_back(onet_image_path(model, static_cast<int>(i)));
  } else {
    const fs::path dir = fs::path(renderings) / model.category / model.model / "rendering";
    v.cameras = load_choy_rendering_metadata((dir / "rendering_metadata.txt").string());
    for (std::size_t i = 0; i < v.cameras.size(); ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "%02d.png", static_cast<int>(i));
      v.images.push_back((dir / name).string());
    }
  }
  for (std::size_t i = 0; i < v.images.size(); ++i)
    if (!fs::is_regular_file(v.images[i]))
      throw Error("shapenet: view " + std::to_string(i) + " of " + model.category + "/" + model.model + " has a camera but no image: '" +
                  v.images[i] + "' is missing");
  return v;
}

EvalGroundTruth load_onet_ground_truth(const OnetModel& model) {
  OnetPoints points = load_onet_points(model);
  OnetPointcloud cloud = load_onet_pointcloud(model);
  const OnetNormalisation &a = points.normalisation, &b = cloud.normalisation;
  bool same = std::abs(a.scale - b.scale) <= 1e-5f * a.scale;
  for (int c = 0; c < 3; ++c) same = same && std::abs(a.loc[c] - b.loc[c]) <= 1e-5f * a.scale;
  if (!same)
    throw Error("shapenet: '" + model.dir + "/pointcloud.npz' has loc " + join_floats(b.loc) + ", scale " +
                std::to_string(b.scale) + " but points.npz loc " + join_floats(a.loc) + ", scale " +
                std::to_string(a.scale) + ": not one normalised frame");
  EvalGroundTruth g;
  g.points = std::move(points.points);
  g.occupancy = std::move(points.occupancy);
  g.surface_points = std::move(cloud.points);
  g.surface_normals = std::move(cloud.normals);
  for (std::size_t c = 0; c < 3; ++c) g.object_to_normalised_loc[c] = a.loc[c];
  g.object_to_normalised_scale = a.scale;
  return g;
}

void prepare_onet_object(const OnetModel& model, const std::string& out_dir, const OnetPrepareOptions& options,
                         std::uint64_t seed, int threads) {
  if (options.rays < 1) throw Error("prepare --onet: need at least one ray per view");
  if (options.meshes.empty()) throw Error("prepare --onet: no ShapeNet mesh folder given (--meshes)");
  // Everything is read and checked before anything is written.
  const OnetViews views = load_onet_views(model, options.renderings);
  const EvalGroundTruth truth = load_onet_ground_truth(model);
  OnetNormalisation n;
  for (std::size_t c = 0; c < 3; ++c) n.loc[c] = static_cast<float>(truth.object_to_normalised_loc[c]);
  n.scale = static_cast<float>(truth.object_to_normalised_scale);
  const std::string mesh_path = shapenet_mesh_path(options.meshes, model);
  if (!fs::is_regular_file(mesh_path))
    throw Error("shapenet: the mesh of " + model.category + "/" + model.model + " is missing: '" + mesh_path + "'");
  TriangleMesh mesh = read_mesh(mesh_path);
  const Eigen::Vector3f loc(n.loc[0], n.loc[1], n.loc[2]);
  for (Eigen::Vector3f& v : mesh.vertices) v = (v - loc) / n.scale;
  const InsideTester tester(mesh);
  std::vector<Image> images;
  for (const std::string& path : views.images) images.push_back(read_image(path));

  const RaySampling sampling;
  const int V = static_cast<int>(views.cameras.size());
  std::mt19937_64 rng(seed);
  fs::create_directories(fs::path(out_dir) / "images");
  ObjectFiles files;
  files.views = V;
  files.rays = options.rays;
  for (int v = 0; v < V; ++v) {
    const Camera& camera = views.cameras[static_cast<std::size_t>(v)];
    const std::vector<Eigen::Vector2d> uv =
        add_view(files, out_dir, v, images[static_cast<std::size_t>(v)], camera, viewpoint_of(camera), rng);
    // The stored float camera is what training and eval see; the samples use it too.
    const Camera stored = Camera::shapenet(camera.R.cast<float>().cast<double>(), camera.t.cast<float>().cast<double>());
    const std::vector<float> xyz = onet_ray_sample_points(stored, n, uv, sampling);
    add_view_occupancy(files, tester.contains(xyz.data(), xyz.size() / 3, InsideMethod::WindingNumber, threads));
  }

  const std::int64_t P = static_cast<std::int64_t>(truth.occupancy.size()),
                     Q = static_cast<std::int64_t>(truth.surface_points.size() / 3);
  files.eval_points = truth.points;
  files.eval_occupancy = truth.occupancy;
  files.surface_points = truth.surface_points;
  files.surface_normals = truth.surface_normals;
  files.cameras_metadata = {{"frame", "shapenet_original"}};
  files.points_metadata = {{"source", "points.npz"}};
  files.surface_metadata = {{"source", "pointcloud.npz"}};

  const nlohmann::json frame = {{"loc", {n.loc[0], n.loc[1], n.loc[2]}}, {"scale", n.scale}};
  const nlohmann::json meta = {
      {"format_version", kDatasetFormatVersion},
      {"rayonet_version", RAYONET_VERSION},
      {"source", mesh_path},
      {"onet_model", model.dir},
      {"views_from", options.renderings.empty() ? "img_choy2016" : options.renderings},
      {"seed", seed},
      {"normalization", frame},
      {"object_to_normalised", frame},
      {"camera_frame", "shapenet_original"},
      {"watertight", tester.watertight()},
      {"inside_test", "winding_number"},
      {"views", V},
      {"rays_per_view", options.rays},
      {"samples_per_ray", sampling.count},
      {"depth_range", {sampling.d_min, sampling.d_max}},
      {"eval_points", P},
      {"surface_points", Q},
      {"bit_order", "big"}};
  write_object_files(out_dir, files, sampling, meta);
}

PrepareSummary prepare_onet_dataset(const std::string& onet_root, const std::string& out_dir,
                                    const OnetPrepareOptions& options,
                                    const std::function<void(const ObjectResult&, int, int)>& on_result) {
  if (!fs::is_directory(onet_root)) throw Error("prepare --onet: '" + onet_root + "' is not a folder");
  // Every model of every split (a category may lack a list), each once, in a fixed order.
  std::map<std::string, std::vector<std::string>> lists[3];  // split -> category -> models
  std::vector<ObjectResult> objects;
  std::set<std::string> seen;
  bool any_list = false;
  for (int s = 0; s < 3; ++s) {
    OnetSplit split;
    try {
      split = list_onet_split(onet_root, kSplits[s]);
    } catch (const Error&) {
      continue;  // no category has this list, or it lists nothing
    }
    any_list = true;
    for (const auto* group : {&split.models, &split.missing}) {
      for (const OnetModel& m : *group) {
        lists[s][m.category].push_back(m.model);
        if (!seen.insert(m.category + "/" + m.model).second) continue;
        ObjectResult r;
        r.category = m.category;
        r.model = m.model;
        r.source = m.dir;
        if (group == &split.missing) {
          r.status = ObjectResult::Status::Failed;
          r.error = "listed in " + m.category + "/" + kSplits[s] + ".lst but its folder '" + m.dir + "' is missing";
        }
        objects.push_back(r);
      }
    }
  }
  if (!any_list || objects.empty())
    throw Error("prepare --onet: '" + onet_root + "' lists no models (no <category>/{train,val,test}.lst)");
  std::sort(objects.begin(), objects.end(), [](const ObjectResult& a, const ObjectResult& b) {
    return std::tie(a.category, a.model) < std::tie(b.category, b.model);
  });

  const PrepareSummary summary = prepare_objects(
      objects, out_dir, options.threads,
      [&](const ObjectResult& r, const std::string& dir, int inner) {
        prepare_onet_object(OnetModel{r.category, r.model, r.source}, dir, options,
                            derive_seed(options.seed, r.category + "/" + r.model), inner);
      },
      on_result);

  // ONet's splits, finished models only, in ONet's order.
  std::set<std::string> categories;
  for (const ObjectResult& r : objects) categories.insert(r.category);
  for (const std::string& category : categories) {
    fs::create_directories(fs::path(out_dir) / category);
    for (int s = 0; s < 3; ++s) {
      std::string text;
      for (const std::string& m : lists[s][category])
        if (fs::exists(fs::path(out_dir) / category / m / "done")) text += m + "\n";
      write_text((fs::path(out_dir) / category / (std::string(kSplits[s]) + ".lst")).string(), text);
    }
  }
  return summary;
}

}  // namespace rayonet::data

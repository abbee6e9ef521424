#include "core/data/prepare.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "core/data/dataset.hpp"
#include "core/data/random.hpp"
#include "core/geometry/inside.hpp"
#include "core/geometry/mesh_io.hpp"
#include "core/geometry/parallel.hpp"
#include "core/geometry/rasterizer.hpp"
#include "core/geometry/rays.hpp"
#include "core/geometry/surface_sample.hpp"
#include "core/io/atomic_file.hpp"
#include "core/io/image.hpp"
#include "core/io/safetensors.hpp"
#include "rayonet/version.hpp"
#include "runtime/error.hpp"

namespace rayonet::data {

namespace fs = std::filesystem;

namespace {

constexpr double kEvalHalfExtent = 0.55;  // SPEC 4: IoU points in [-0.55, 0.55]^3
const std::set<std::string> kMeshExtensions = {".obj", ".off", ".ply", ".stl"};

HostTensor f32(const std::string& name, Shape shape, std::vector<float> values) {
  HostTensor t;
  t.name = name;
  t.shape = std::move(shape);
  t.values = std::move(values);
  return t;
}

HostTensor u8(const std::string& name, Shape shape, std::vector<std::uint8_t> bytes) {
  HostTensor t;
  t.name = name;
  t.dtype = DType::U8;
  t.shape = std::move(shape);
  t.bytes = std::move(bytes);
  return t;
}

void append(std::vector<float>& out, const Eigen::Vector3d& v) {
  for (int c = 0; c < 3; ++c) out.push_back(static_cast<float>(v[c]));
}

void write_text(const std::string& path, const std::string& text) {
  write_file_atomically(path, [&](std::ostream& out) { out << text; });
}

}  // namespace

void prepare_object(const TriangleMesh& input, const std::string& out_dir, const PrepareOptions& o,
                    std::uint64_t seed, const std::string& source, int threads, const Appearance* appearance) {
  if (o.views < 1 || o.rays < 1 || o.eval_points < 1)
    throw Error("prepare: need at least one view, ray and evaluation point");
  TriangleMesh mesh = input;
  const Normalization norm = normalize_mesh(mesh);
  const InsideTester tester(mesh);
  const RaySampling sampling;  // SPEC 2: 128 z-depths in [0.63, 2.16]
  std::mt19937_64 rng(seed);
  std::mt19937_64 light_rng(derive_seed(seed, "lighting"));
  RenderOptions render;
  if (appearance) {
    if (appearance->face_material.size() != mesh.faces.size())
      throw Error("prepare: the appearance has " + std::to_string(appearance->face_material.size()) +
                  " face materials for a mesh of " + std::to_string(mesh.faces.size()) + " faces");
    render.albedo = [appearance](int face, const Eigen::Vector3f& p) { return appearance->albedo(face, p); };
  }
  fs::create_directories(fs::path(out_dir) / "images");

  ObjectFiles files;
  files.views = o.views;
  files.rays = o.rays;
  for (int v = 0; v < o.views; ++v) {
    const ViewRanges& r = o.ranges;
    const double az = uniform(rng, r.azimuth_min, r.azimuth_max), el = uniform(rng, r.elevation_min, r.elevation_max),
                 dist = uniform(rng, r.distance_min, r.distance_max);
    const Camera camera = camera_from_viewpoint(az, el, dist);
    if (appearance) {
      const Lighting light = random_lighting(light_rng);
      render.light_direction = light.direction;
      render.ambient = light.ambient;
    }
    const std::vector<Eigen::Vector2d> uv =
        add_view(files, out_dir, v, render_mesh(mesh, camera, render).image, camera, {az, el, dist}, rng);
    const std::vector<float> xyz = ray_sample_points(camera, uv, sampling, Frame::Object);
    add_view_occupancy(files, tester.contains(xyz.data(), xyz.size() / 3, InsideMethod::Automatic, threads));
  }

  std::vector<Eigen::Vector3f> eval(static_cast<std::size_t>(o.eval_points));
  std::vector<float> eval_xyz;
  for (Eigen::Vector3f& p : eval) {
    for (int c = 0; c < 3; ++c) p[c] = static_cast<float>(uniform(rng, -kEvalHalfExtent, kEvalHalfExtent));
    append(eval_xyz, p.cast<double>());
  }
  const std::vector<std::uint8_t> eval_occ = tester.contains(eval, InsideMethod::Automatic, threads);
  SurfaceSamples surface = sample_surface(mesh, o.eval_points, rng);

  files.eval_points = std::move(eval_xyz);
  files.eval_occupancy = eval_occ;
  files.surface_points = std::move(surface.points);
  files.surface_normals = std::move(surface.normals);

  const bool parity = tester.resolve(InsideMethod::Automatic) == InsideMethod::RayParity;
  nlohmann::json meta = {
      {"format_version", kDatasetFormatVersion},
      {"rayonet_version", RAYONET_VERSION},
      {"source", source},
      {"seed", seed},
      {"normalization", {{"loc", {norm.loc.x(), norm.loc.y(), norm.loc.z()}}, {"scale", norm.scale}}},
      {"watertight", tester.watertight()},
      {"inside_test", parity ? "ray_parity" : "winding_number"},
      {"views", o.views},
      {"rays_per_view", o.rays},
      {"samples_per_ray", sampling.count},
      {"depth_range", {sampling.d_min, sampling.d_max}},
      {"eval_points", o.eval_points},
      {"surface_points", o.eval_points},
      {"view_ranges",
       {{"azimuth", {o.ranges.azimuth_min, o.ranges.azimuth_max}},
        {"elevation", {o.ranges.elevation_min, o.ranges.elevation_max}},
        {"distance", {o.ranges.distance_min, o.ranges.distance_max}}}},
      {"bit_order", "big"}};
  if (appearance) meta["appearance"] = true;  // materials per part, a random light per view
  write_object_files(out_dir, files, sampling, meta);
}

std::vector<Eigen::Vector2d> add_view(ObjectFiles& files, const std::string& dir, int v, const Image& image,
                                      const Camera& camera, const Eigen::Vector3d& viewpoint, std::mt19937_64& rng) {
  char name[32];
  std::snprintf(name, sizeof name, "%02d.png", v);
  write_image((fs::path(dir) / "images" / name).string(), image);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      files.K.push_back(static_cast<float>(camera.K(i, j)));
      files.R.push_back(static_cast<float>(camera.R(i, j)));
    }
    files.t.push_back(static_cast<float>(camera.t[i]));
  }
  for (int i = 0; i < 3; ++i) files.viewpoints.push_back(static_cast<float>(viewpoint[i]));
  std::vector<Eigen::Vector2d> uv(static_cast<std::size_t>(files.rays));
  for (Eigen::Vector2d& p : uv) {
    p = {uniform01(rng), uniform01(rng)};
    files.uv.insert(files.uv.end(), {static_cast<float>(p.x()), static_cast<float>(p.y())});
  }
  return uv;
}

void add_view_occupancy(ObjectFiles& files, const std::vector<std::uint8_t>& occupancy) {
  const std::vector<std::uint8_t> packed = pack_bits(occupancy);
  files.ray_bits.insert(files.ray_bits.end(), packed.begin(), packed.end());
}

void write_object_files(const std::string& out_dir, const ObjectFiles& f, const RaySampling& sampling,
                        const nlohmann::json& meta) {
  const std::string dir = out_dir + "/";
  const std::int64_t V = f.views, T = f.rays, P = static_cast<std::int64_t>(f.eval_occupancy.size()),
                     Q = static_cast<std::int64_t>(f.surface_points.size() / 3), bytes_per_ray = (sampling.count + 7) / 8;
  TensorFile cams;
  cams.metadata = f.cameras_metadata;
  cams.tensors = {f32("K", {V, 3, 3}, f.K), f32("R", {V, 3, 3}, f.R), f32("t", {V, 3}, f.t),
                  f32("viewpoint", {V, 3}, f.viewpoints)};
  save_safetensors(dir + "cameras.safetensors", cams);
  TensorFile rays;
  rays.metadata = {{"samples", std::to_string(sampling.count)}, {"d_min", std::to_string(sampling.d_min)},
                   {"d_max", std::to_string(sampling.d_max)}, {"bit_order", "big"}};
  rays.tensors = {f32("uv", {V, T, 2}, f.uv), u8("occupancy", {V, T, bytes_per_ray}, f.ray_bits)};
  save_safetensors(dir + "rays.safetensors", rays);
  TensorFile points;
  points.metadata = f.points_metadata;
  points.metadata["count"] = std::to_string(P);
  points.metadata["bit_order"] = "big";
  points.tensors = {f32("points", {P, 3}, f.eval_points), u8("occupancy", {(P + 7) / 8}, pack_bits(f.eval_occupancy))};
  save_safetensors(dir + "points.safetensors", points);
  TensorFile surf;
  surf.metadata = f.surface_metadata;
  surf.tensors = {f32("points", {Q, 3}, f.surface_points), f32("normals", {Q, 3}, f.surface_normals)};
  save_safetensors(dir + "surface.safetensors", surf);
  write_text(dir + "meta.json", meta.dump(2) + "\n");
  write_text(dir + "done", "");  // last: its presence means every file above is complete
}

PrepareSummary prepare_objects(
    std::vector<ObjectResult>& objects, const std::string& out_dir, int threads,
    const std::function<void(const ObjectResult&, const std::string& dir, int inner_threads)>& prepare_one,
    const std::function<void(const ObjectResult&, int done, int total)>& on_result) {
  const int total = static_cast<int>(objects.size());
  const int workers = resolve_threads(threads, total);
  const int inner = std::max(1, resolve_threads(threads, 1 << 30) / workers);  // threads per object's queries
  PrepareSummary summary;
  std::mutex mutex;
  std::atomic<int> next{0};
  int done = 0;
  const auto work = [&] {
    for (int i = next++; i < total; i = next++) {
      ObjectResult& r = objects[static_cast<std::size_t>(i)];
      const std::string dir = (fs::path(out_dir) / r.category / r.model).string();
      if (r.status != ObjectResult::Status::Failed) {
        if (fs::exists(fs::path(dir) / "done")) {
          r.status = ObjectResult::Status::Skipped;
        } else {
          try {
            prepare_one(r, dir, inner);
          } catch (const std::exception& e) {
            r.status = ObjectResult::Status::Failed;
            r.error = e.what();
          }
        }
      }
      const std::lock_guard<std::mutex> lock(mutex);
      (r.status == ObjectResult::Status::Prepared ? summary.prepared
       : r.status == ObjectResult::Status::Skipped ? summary.skipped
                                                    : summary.failed)++;
      if (on_result) on_result(r, ++done, total);
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (std::thread& th : pool) th.join();
  return summary;
}

PrepareSummary prepare_dataset(const std::string& mesh_dir, const std::string& out_dir, const PrepareOptions& options,
                               const std::function<void(const ObjectResult&, int, int)>& on_result) {
  if (!fs::is_directory(mesh_dir)) throw Error("prepare: '" + mesh_dir + "' is not a folder");
  // Objects in a fixed order: categories, then files, sorted by name.
  std::vector<ObjectResult> objects;
  std::vector<fs::path> categories;
  for (const auto& e : fs::directory_iterator(mesh_dir))
    if (e.is_directory()) categories.push_back(e.path());
  std::sort(categories.begin(), categories.end());
  std::map<std::string, std::vector<std::string>> models;  // category -> models found
  for (const fs::path& c : categories) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(c)) {
      std::string ext = e.path().extension().string();
      for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (e.is_regular_file() && kMeshExtensions.count(ext)) files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      ObjectResult r;
      r.category = c.filename().string();
      r.model = f.stem().string();
      r.source = f.string();
      auto& names = models[r.category];
      if (std::find(names.begin(), names.end(), r.model) != names.end()) {
        r.status = ObjectResult::Status::Failed;  // two files would write one folder
        r.error = "another mesh file of this category has the same name";
      } else {
        names.push_back(r.model);
      }
      objects.push_back(r);
    }
  }
  if (objects.empty()) throw Error("prepare: no meshes in '" + mesh_dir + "' (expected <category>/<model>.obj|off|ply|stl)");

  const PrepareSummary summary = prepare_objects(
      objects, out_dir, options.threads,
      [&](const ObjectResult& r, const std::string& dir, int inner) {
        const TriangleMesh mesh = read_mesh(r.source);
        const std::string look = appearance_path(r.source);
        if (!fs::exists(look)) {
          prepare_object(mesh, dir, options, derive_seed(options.seed, r.category + "/" + r.model), r.source, inner);
          return;
        }
        const Appearance appearance = read_appearance(look, mesh.faces.size());
        prepare_object(mesh, dir, options, derive_seed(options.seed, r.category + "/" + r.model), r.source, inner,
                       &appearance);
      },
      on_result);

  // Splits: a seeded Fisher-Yates shuffle of every model found, cut 80/10/10, so a model's
  // split does not change when other objects failed; only finished objects are listed.
  for (auto& [category, names] : models) {
    std::mt19937_64 rng(derive_seed(options.seed, "split/" + category));
    for (std::size_t i = names.size(); i > 1; --i) std::swap(names[i - 1], names[uniform_index(rng, i)]);
    const std::size_t n = names.size(), n_val = (n + 5) / 10, n_test = (n + 5) / 10;
    const std::size_t bounds[4] = {0, n - n_val - n_test, n - n_test, n};
    const char* split_names[3] = {"train", "val", "test"};
    for (int s = 0; s < 3; ++s) {
      std::vector<std::string> listed;
      for (std::size_t k = bounds[s]; k < bounds[s + 1]; ++k)
        if (fs::exists(fs::path(out_dir) / category / names[k] / "done")) listed.push_back(names[k]);
      std::sort(listed.begin(), listed.end());
      std::string text;
      for (const std::string& m : listed) text += m + "\n";
      fs::create_directories(fs::path(out_dir) / category);
      write_text((fs::path(out_dir) / category / (std::string(split_names[s]) + ".lst")).string(), text);
    }
  }
  return summary;
}

}  // namespace rayonet::data

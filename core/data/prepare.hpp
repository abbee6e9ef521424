// `rayonet prepare`: a mesh collection to Ray-ONet training and evaluation data (SPEC.md
// sections 2 and 4; the file format is docs/DATASET_FORMAT.md). Each object is normalised
// (SPEC 4), rendered from random viewpoints that mimic 3D-R2N2, and given per-view ray
// occupancies, uniform evaluation points with occupancy and area-weighted surface samples.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <random>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/data/appearance.hpp"
#include "core/geometry/mesh.hpp"
#include "core/geometry/rays.hpp"
#include "core/io/image.hpp"

namespace rayonet::data {

// Viewpoints: azimuth U[0, 360), elevation U[25, 30] degrees as 3D-R2N2; distance
// U[0.65, 0.85] * 1.9 = U[1.235, 1.615] (3D-R2N2's distance ratio range with our own factor):
// then a sphere of radius 0.5 around the origin (what a normalised object mostly fills) is
// wholly in the image (distance >= 0.5 / sin(half field of view 24.6 deg) = 1.203) and in the
// SPEC depth range [0.63, 2.16] (1.235 - 0.5 >= 0.63, 1.615 + 0.5 <= 2.16).
struct ViewRanges {
  double azimuth_min = 0, azimuth_max = 360;
  double elevation_min = 25, elevation_max = 30;
  double distance_min = 0.65 * 1.9, distance_max = 0.85 * 1.9;
};

struct PrepareOptions {
  int views = 24;
  int rays = 5000;            // per view
  int eval_points = 100000;   // uniform points, and as many surface points
  std::uint64_t seed = 0;
  int threads = 0;            // 0: every hardware thread
  ViewRanges ranges;
};

// Writes one object's folder (images/, cameras, rays, points, surface, meta.json, then the
// `done` marker). `mesh` is normalised here; `seed` drives every random choice. With an
// appearance (synth's materials) the renders use it under a random light per view
// (random_lighting, from a stream of its own: cameras, rays and points stay those of `seed`).
void prepare_object(const TriangleMesh& mesh, const std::string& out_dir, const PrepareOptions& options,
                    std::uint64_t seed, const std::string& source = "", int threads = 1,
                    const Appearance* appearance = nullptr);

// One object's arrays in the dataset format (docs/DATASET_FORMAT.md) as prepare and prepare
// --onet make them, for write_object_files. V views of T rays, P evaluation points, Q surface
// points; the *_metadata maps add keys of the writer's own to those files.
struct ObjectFiles {
  std::int64_t views = 0, rays = 0;
  std::vector<float> K, R, t, viewpoints;  // [V, 3, 3], [V, 3, 3], [V, 3], [V, 3]
  std::vector<float> uv;                   // [V, T, 2]
  std::vector<std::uint8_t> ray_bits;      // [V, T, ceil(samples / 8)], bits big-endian
  std::vector<float> eval_points;          // [P, 3]
  std::vector<std::uint8_t> eval_occupancy;           // P values 0/1, packed when written
  std::vector<float> surface_points, surface_normals;  // [Q, 3]
  std::map<std::string, std::string> cameras_metadata, points_metadata, surface_metadata;
};

// Adds view v to files: its image written to dir/images/<vv>.png, its camera's K, R, t and its
// viewpoint (azimuth, elevation, distance) appended, and files.rays image points drawn
// uniformly from rng, appended to files.uv and returned (for add_view_occupancy).
std::vector<Eigen::Vector2d> add_view(ObjectFiles& files, const std::string& dir, int v, const Image& image,
                                      const Camera& camera, const Eigen::Vector3d& viewpoint, std::mt19937_64& rng);

// Appends one view's ray occupancies (0/1 per sample, rays in the order of its image points)
// to files.ray_bits, packed.
void add_view_occupancy(ObjectFiles& files, const std::vector<std::uint8_t>& occupancy);

// Writes cameras, rays, points and surface .safetensors and meta.json (`meta`, built by the
// caller) into dir, then, last, the `done` marker. The rays' depth sampling goes into
// rays.safetensors.
void write_object_files(const std::string& dir, const ObjectFiles& files, const RaySampling& sampling,
                        const nlohmann::json& meta);

struct ObjectResult {
  std::string category, model, source;
  enum class Status { Prepared, Skipped, Failed } status = Status::Prepared;
  std::string error;  // for Failed
};

struct PrepareSummary {
  int prepared = 0, skipped = 0, failed = 0;
};

// Prepares every object of `objects` not already Failed into OUT_DIR/<category>/<model>/ on
// resolve_threads(threads, objects) workers: those whose folder has the `done` marker become
// Skipped, those whose prepare_one throws become Failed with the error, and the others go on.
// prepare_one(object, folder, threads_per_object) writes one object; on_result is called once
// per object, from one thread at a time. The shared loop of prepare_dataset and
// prepare_onet_dataset.
PrepareSummary prepare_objects(
    std::vector<ObjectResult>& objects, const std::string& out_dir, int threads,
    const std::function<void(const ObjectResult&, const std::string& dir, int inner_threads)>& prepare_one,
    const std::function<void(const ObjectResult&, int done, int total)>& on_result);

// MESH_DIR/<category>/<model>.{obj,off,ply,stl} (any case) -> OUT_DIR/<category>/<model>/,
// rendered with MESH_DIR/<category>/<model>.appearance.json where there is one.
// Objects whose folder has the `done` marker are skipped; objects run in parallel on
// options.threads workers; a mesh that cannot be read or prepared is reported through
// on_result (status Failed, with the error) and the others go on. on_result is called once per
// object, from one thread at a time. Writes OUT_DIR/<category>/{train,val,test}.lst (80/10/10
// of the category's models, shuffled by options.seed; only finished objects are listed).
// Error when MESH_DIR holds no meshes.
PrepareSummary prepare_dataset(const std::string& mesh_dir, const std::string& out_dir, const PrepareOptions& options,
                               const std::function<void(const ObjectResult&, int done, int total)>& on_result = {});

// numpy.packbits order (bitorder="big"): bit i of the input goes to byte i / 8, bit 7 - i % 8
// (the first sample is the most significant bit); a partial last byte is zero-padded.
std::vector<std::uint8_t> pack_bits(const std::vector<std::uint8_t>& bits);
std::vector<std::uint8_t> unpack_bits(const std::vector<std::uint8_t>& packed, std::size_t count);

}  // namespace rayonet::data

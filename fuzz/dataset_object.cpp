#include "fuzz/dataset_object.hpp"

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/data/dataset.hpp"
#include "core/io/safetensors.hpp"

namespace rayonet::fuzz {

namespace {

HostTensor f32(const std::string& name, const Shape& shape, float value) {
  return {name, DType::F32, shape, std::vector<float>(static_cast<std::size_t>(shape_numel(shape)), value), {}};
}

HostTensor u8(const std::string& name, const Shape& shape, std::uint8_t value) {
  HostTensor t{name, DType::U8, shape, {}, {}};
  t.bytes.assign(static_cast<std::size_t>(shape_numel(shape)), value);
  return t;
}

}  // namespace

void write_valid_object(const std::string& dir) {
  const std::int64_t V = 2, T = 3, samples = 10, P = 9, Q = 4;
  const nlohmann::json meta = {{"format_version", data::kDatasetFormatVersion},
                               {"views", V},
                               {"rays_per_view", T},
                               {"samples_per_ray", samples},
                               {"eval_points", P},
                               {"surface_points", Q},
                               {"object_to_normalised", {{"loc", {0.0, 0.1, 0.2}}, {"scale", 2.0}}}};
  std::ofstream(dir + "/meta.json") << meta.dump(2) << "\n";
  save_safetensors(dir + "/cameras.safetensors",
                   {{}, {f32("K", {V, 3, 3}, 100.0f), f32("R", {V, 3, 3}, 0.5f), f32("t", {V, 3}, 1.0f)}});
  save_safetensors(dir + "/rays.safetensors",
                   {{{"bit_order", "big"}}, {f32("uv", {V, T, 2}, 0.25f), u8("occupancy", {V, T, (samples + 7) / 8}, 0x5a)}});
  save_safetensors(dir + "/points.safetensors",
                   {{}, {f32("points", {P, 3}, -0.5f), u8("occupancy", {(P + 7) / 8}, 0x81)}});
  save_safetensors(dir + "/surface.safetensors", {{}, {f32("points", {Q, 3}, 0.5f), f32("normals", {Q, 3}, 1.0f)}});
}

}  // namespace rayonet::fuzz

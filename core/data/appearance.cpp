#include "core/data/appearance.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/data/random.hpp"
#include "core/io/atomic_file.hpp"
#include "runtime/error.hpp"

namespace rayonet::data {

namespace {

const char* const kPatternNames[] = {"plain", "stripes", "checks", "noise"};

// A hash of an integer lattice point to [0, 1): the same on every platform, unlike std::hash.
float lattice_value(int x, int y, int z) {
  std::uint64_t h = 1469598103934665603ull;
  for (const int c : {x, y, z}) h = (h ^ static_cast<std::uint32_t>(c)) * 1099511628211ull;
  h ^= h >> 29;
  return static_cast<float>(h % 65536) / 65536.0f;
}

// Trilinear value noise with a smooth step between lattice points, in [0, 1).
float value_noise(const Eigen::Vector3f& p) {
  const Eigen::Vector3f f = p.array().floor();
  const Eigen::Vector3f t = p - f;
  const Eigen::Vector3f s = t.array() * t.array() * (3.0f - 2.0f * t.array());
  const int x = static_cast<int>(f.x()), y = static_cast<int>(f.y()), z = static_cast<int>(f.z());
  float value = 0;
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
    const float w = (dx ? s.x() : 1 - s.x()) * (dy ? s.y() : 1 - s.y()) * (dz ? s.z() : 1 - s.z());
    value += w * lattice_value(x + dx, y + dy, z + dz);
  }
  return value;
}

Eigen::Vector3f random_color(std::mt19937_64& rng) {
  return Eigen::Vector3f(static_cast<float>(uniform(rng, 0.05, 0.95)), static_cast<float>(uniform(rng, 0.05, 0.95)),
                         static_cast<float>(uniform(rng, 0.05, 0.95)));
}

nlohmann::json vec_json(const Eigen::Vector3f& v) { return {v.x(), v.y(), v.z()}; }

Eigen::Vector3f json_vec(const nlohmann::json& j, const std::string& path, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_array() || it->size() != 3)
    throw Error("'" + path + "': a material's '" + key + "' must be an array of 3 numbers");
  Eigen::Vector3f v;
  for (int c = 0; c < 3; ++c) {
    if (!(*it)[c].is_number()) throw Error("'" + path + "': a material's '" + key + "' must hold numbers");
    v[c] = (*it)[c].get<float>();
  }
  return v;
}

}  // namespace

Eigen::Vector3f Appearance::albedo(int face, const Eigen::Vector3f& p) const {
  if (face < 0 || static_cast<std::size_t>(face) >= face_material.size())
    throw Error("appearance: face " + std::to_string(face) + " of " + std::to_string(face_material.size()));
  const int index = face_material[static_cast<std::size_t>(face)];
  if (index < 0 || static_cast<std::size_t>(index) >= materials.size())
    throw Error("appearance: material " + std::to_string(index) + " of " + std::to_string(materials.size()));
  const Material& m = materials[static_cast<std::size_t>(index)];
  const Eigen::Vector3f q = p / m.period;
  float mix = 0;  // 0: color, 1: color2
  switch (m.pattern) {
    case Pattern::Plain:
      break;
    case Pattern::Stripes:
      mix = static_cast<float>(static_cast<long>(std::floor(q.dot(m.axis))) & 1);
      break;
    case Pattern::Checks:
      mix = static_cast<float>(static_cast<long>(std::floor(q.x()) + std::floor(q.y()) + std::floor(q.z())) & 1);
      break;
    case Pattern::Noise:
      mix = value_noise(q);
      break;
  }
  return (1 - mix) * m.color + mix * m.color2;
}

std::vector<Material> random_materials(int parts, std::mt19937_64& rng) {
  std::vector<Eigen::Vector3f> palette(1 + uniform_index(rng, 3));
  for (Eigen::Vector3f& c : palette) c = random_color(rng);
  std::vector<Material> materials(static_cast<std::size_t>(parts));
  for (Material& m : materials) {
    m.color = palette[uniform_index(rng, palette.size())];
    const double kind = uniform01(rng);
    m.pattern = kind < 1.0 / 3 ? Pattern::Plain : kind < 5.0 / 9 ? Pattern::Stripes
                : kind < 7.0 / 9                                 ? Pattern::Checks
                                                                 : Pattern::Noise;
    m.color2 = random_color(rng);
    m.period = static_cast<float>(uniform(rng, 0.03, 0.15));
    const Eigen::Vector3f axis(static_cast<float>(uniform(rng, -1, 1)), static_cast<float>(uniform(rng, -1, 1)),
                               static_cast<float>(uniform(rng, -1, 1)));
    m.axis = axis.norm() > 1e-3f ? Eigen::Vector3f(axis.normalized()) : Eigen::Vector3f::UnitY();
  }
  return materials;
}

Lighting random_lighting(std::mt19937_64& rng) {
  // Camera axes: x right, y down, z forward; the light comes from the camera's side (-z) and
  // from anywhere within about 70 degrees of the viewing direction.
  Lighting l;
  l.direction = Eigen::Vector3f(static_cast<float>(uniform(rng, -1.5, 1.5)), static_cast<float>(uniform(rng, -1.5, 1)),
                                -1.0f)
                    .normalized();
  l.ambient = static_cast<float>(uniform(rng, 0.15, 0.5));
  return l;
}

std::string appearance_path(const std::string& mesh_path) {
  return std::filesystem::path(mesh_path).replace_extension(".appearance.json").string();
}

void write_appearance(const std::string& path, const Appearance& a) {
  nlohmann::json j = {{"materials", nlohmann::json::array()}, {"face_material", a.face_material}};
  for (const Material& m : a.materials)
    j["materials"].push_back({{"color", vec_json(m.color)},
                              {"color2", vec_json(m.color2)},
                              {"pattern", kPatternNames[static_cast<int>(m.pattern)]},
                              {"period", m.period},
                              {"axis", vec_json(m.axis)}});
  write_file_atomically(path, [&](std::ostream& out) { out << j.dump() << "\n"; });
}

Appearance read_appearance(const std::string& path, std::size_t face_count) {
  std::ifstream in(path);
  if (!in) throw Error("cannot open '" + path + "'");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error("'" + path + "' is not valid JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("materials") || !j["materials"].is_array() || !j.contains("face_material") ||
      !j["face_material"].is_array())
    throw Error("'" + path + "' needs arrays 'materials' and 'face_material'");
  Appearance a;
  for (const nlohmann::json& mj : j["materials"]) {
    if (!mj.is_object()) throw Error("'" + path + "': every material must be an object");
    Material m;
    m.color = json_vec(mj, path, "color");
    m.color2 = json_vec(mj, path, "color2");
    m.axis = json_vec(mj, path, "axis");
    const std::string pattern = mj.value("pattern", std::string());
    bool known = false;
    for (int p = 0; p < 4; ++p)
      if (pattern == kPatternNames[p]) {
        m.pattern = static_cast<Pattern>(p);
        known = true;
      }
    if (!known) throw Error("'" + path + "': unknown pattern '" + pattern + "'");
    if (!mj.contains("period") || !mj["period"].is_number() || !(mj["period"].get<float>() > 0))
      throw Error("'" + path + "': a material's 'period' must be a positive number");
    m.period = mj["period"].get<float>();
    a.materials.push_back(m);
  }
  for (const nlohmann::json& f : j["face_material"]) {
    if (!f.is_number_integer() || f.get<long>() < 0 || f.get<std::size_t>() >= a.materials.size())
      throw Error("'" + path + "': face_material entries must index its " + std::to_string(a.materials.size()) +
                  " materials");
    a.face_material.push_back(f.get<int>());
  }
  if (a.face_material.size() != face_count)
    throw Error("'" + path + "' has " + std::to_string(a.face_material.size()) + " face materials for a mesh of " +
                std::to_string(face_count) + " faces");
  return a;
}

}  // namespace rayonet::data

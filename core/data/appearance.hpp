// How a synth object looks in its renders: a material (colour and procedural pattern) per part
// and the part of every face. `rayonet synth` writes it next to each mesh as
// <model>.appearance.json; `rayonet prepare` renders with it when that file is there (and with
// the plain grey albedo of the rasteriser otherwise), under a random light per view.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace rayonet::data {

enum class Pattern { Plain, Stripes, Checks, Noise };

// Patterns are functions of the object-frame point, so they stay on the surface from every
// view: stripes across `axis`, a 3D checkerboard, or smooth value noise, each with a cell size
// of `period` and blending `color` with `color2`.
struct Material {
  Eigen::Vector3f color{0.62f, 0.68f, 0.78f}, color2{0.62f, 0.68f, 0.78f};
  Pattern pattern = Pattern::Plain;
  float period = 0.1f;
  Eigen::Vector3f axis{0, 1, 0};  // unit; stripes only
};

struct Appearance {
  std::vector<Material> materials;
  std::vector<int> face_material;  // one per mesh face, indexing materials

  // The albedo of face `face` at object point p. Error when face or its material is out of range.
  Eigen::Vector3f albedo(int face, const Eigen::Vector3f& p) const;
};

// `parts` materials drawn from a palette of 1 to 3 random colours with random patterns (a
// third of the parts plain), for a mesh whose faces belong to parts 0 .. parts - 1.
std::vector<Material> random_materials(int parts, std::mt19937_64& rng);

// The light of one rendered view: a direction towards the light in camera coordinates (from
// the viewer's side, so the visible faces are mostly lit) and the ambient share.
struct Lighting {
  Eigen::Vector3f direction{-0.3f, -0.5f, -1.0f};
  float ambient = 0.3f;
};
Lighting random_lighting(std::mt19937_64& rng);

// <mesh path without its extension>.appearance.json: where synth writes a mesh's appearance.
std::string appearance_path(const std::string& mesh_path);
void write_appearance(const std::string& path, const Appearance& appearance);
// Error naming the file when it cannot be read or is malformed; face_count is the mesh's.
Appearance read_appearance(const std::string& path, std::size_t face_count);

}  // namespace rayonet::data

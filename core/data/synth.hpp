// Procedural object meshes for working without ShapeNet (`rayonet synth`): a few categories of
// randomised watertight shapes, each normalised as SPEC.md section 4 (bounding-box centre at
// the origin, longest edge 1), object +y up as in ShapeNet. Shapes depend only on the category
// and the seed, identically on every platform (core/data/random.hpp).
//   box       a box of random proportions, turned about +y
//   ellipsoid a subdivided icosahedron with random semi-axes, randomly rotated
//   cylinder  a 48-sided prism with caps, random radius and height, randomly rotated
//   torus     random ring and tube radii, randomly rotated
//   chair     seat on four legs with a backrest, random proportions
//   table     top on four legs, random proportions and leg inset
// Chairs and tables are the boundary of a union of boxes on the grid of their planes, so
// touching parts make one closed, consistently oriented surface (no inner faces).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/geometry/mesh.hpp"

namespace rayonet::data {

const std::vector<std::string>& synth_categories();

// One normalised, watertight mesh (CCW outward). Error for an unknown category.
TriangleMesh synth_mesh(const std::string& category, std::uint64_t seed);

struct SynthOptions {
  int per_category = 10;
  std::uint64_t seed = 0;
  std::vector<std::string> categories;  // empty: all of synth_categories()
};

// Writes out_dir/<category>/<NNNN>.obj for NNNN = 0000 .. per_category - 1; object NNNN of a
// category uses derive_seed(seed, "<category>/<NNNN>"). Returns the paths written. Error for
// an unknown category or per_category < 1.
std::vector<std::string> write_synth_dataset(const std::string& out_dir, const SynthOptions& options);

}  // namespace rayonet::data

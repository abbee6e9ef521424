// Procedural object meshes for working without ShapeNet (`rayonet synth`): the 13 ShapeNet
// classes the papers report, built from primitives, with randomised proportions and optional
// parts so that each category varies within itself, and a material per part (appearance.hpp).
// Every mesh is watertight and outward (CCW) oriented, normalised as SPEC.md section 4 (bounding-box centre at the origin, longest edge 1), object +y up as in
// ShapeNet (furniture faces +z, car and airplane noses point to +x). Shapes depend only on the
// category and the seed, identically on every platform (core/data/random.hpp); the materials
// come from a stream of their own, so adding them left every earlier shape unchanged.
//   airplane  fuselage (capsule narrowing and rising to the tail), swept tapered wings, tail
//             fin, stabilisers (low or T-tail), 0-2 engines per wing
//   bench     one board or 2-4 slats on two cross beams; four or six legs or side panels;
//             optional backrest (1-3 boards between posts) and arm rests
//   cabinet   a body on a plinth, short legs or the floor; 1-2 doors, 2-5 drawers or drawers
//             over doors, each with a knob; optional overhanging top
//   car       rounded body, trapezoidal cabin, four wheels; random proportions
//   chair     seat on four legs, backrest (slab, or posts with a top rail); optional arm rests,
//             leg stretchers, leg inset; random seat size, back height, leg thickness
//   display   a panel with a glass, optionally a deep (CRT-like) back; on a neck and foot, two
//             feet or a box base
//   lamp      base disc, thin pole, conical or cylindrical shade; straight (table/floor lamp
//             heights) or a two-segment desk-lamp arm with a tilted shade
//   loudspeaker  a rounded box (bookshelf to tower) or a cylinder with 1-3 drivers, an optional
//             tweeter and feet
//   rifle     receiver, barrel, stock, slanted grip; optional magazine, handguard, scope
//   sofa      base, backrest, two arm rests, 1-3 seat cushions, optional feet; random length/depth
//   table     rectangular or round top on four legs (optional lower shelf) or on a central
//             pedestal with a disc or cross foot
//   telephone an upright handset: a rounded slab with a screen, or a screen over a keypad;
//             optional camera bump and side buttons
//   vessel    a hull with a pointed bow and a narrower keel, 0-3 stepped cabins, and a funnel,
//             a mast with a sail, or neither
// Two more categories, of the eight the demo model was trained on, are made when named:
//   shelf     bookcase: two sides, top and bottom boards, 2-5 shelves, optional back panel/plinth
//   mug       hollow (optionally tapered) cylinder with a real wall, a bottom and an open top,
//             and a ring handle cut where it enters the wall
// Box-only designs (benches, cabinets, chairs, displays, rectangular four-legged tables, sofas,
// shelves) are the exact boundary of a union of boxes on the grid of their planes, so touching
// parts make one closed, consistently oriented surface (no inner faces). The others are the union (minimum) of the
// parts' signed distance functions sampled on a grid, a third of the thinnest part's thickness
// apart (64 to 192 samples along the longest side), and extracted with our marching cubes,
// which closes every surface.
// Four primitive categories are not in the default list but can be asked for by name (simple
// shapes for tests and debugging):
//   box       a box of random proportions, turned about +y
//   ellipsoid a subdivided icosahedron with random semi-axes, randomly rotated
//   cylinder  a 48-sided prism with caps, random radius and height, randomly rotated
//   torus     random ring and tube radii, randomly rotated
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/data/appearance.hpp"
#include "core/geometry/mesh.hpp"

namespace rayonet::data {

// The 13 ShapeNet categories above: what `rayonet synth` makes by default.
const std::vector<std::string>& synth_categories();
// The demo model's eight (chair, table, sofa, shelf, lamp, mug, car, airplane): made when named.
const std::vector<std::string>& synth_demo_categories();
// box, ellipsoid, cylinder, torus: made only when named.
const std::vector<std::string>& synth_primitive_categories();

struct SynthObject {
  TriangleMesh mesh;
  Appearance appearance;  // a material per part, the part of every face
};

// One normalised, watertight mesh (CCW outward) and its materials. Error for an unknown
// category (in none of the three lists).
SynthObject synth_object(const std::string& category, std::uint64_t seed);
TriangleMesh synth_mesh(const std::string& category, std::uint64_t seed);  // synth_object's mesh

struct SynthOptions {
  int per_category = 10;
  std::uint64_t seed = 0;
  std::vector<std::string> categories;  // empty: all of synth_categories()
};

// Writes out_dir/<category>/<NNNN>.obj and its <NNNN>.appearance.json for NNNN = 0000 ..
// per_category - 1; object NNNN of a category uses derive_seed(seed, "<category>/<NNNN>").
// Returns the mesh paths written. Error for an unknown category or per_category < 1.
std::vector<std::string> write_synth_dataset(const std::string& out_dir, const SynthOptions& options);

}  // namespace rayonet::data

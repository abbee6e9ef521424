// Area-weighted random points on a triangle mesh with their face normals: the surface samples
// of the prepared data (core/data/prepare) and of predicted meshes in evaluation (core/eval).
#pragma once

#include <random>
#include <vector>

#include "core/geometry/mesh.hpp"

namespace rayonet {

// Points and unit normals as x, y, z triples ([n, 3] row-major, as safetensors stores them).
struct SurfaceSamples {
  std::vector<float> points, normals;

  std::size_t size() const { return points.size() / 3; }
};

// Total area of the faces.
double surface_area(const TriangleMesh& mesh);

// n points on the surface: each triangle chosen with probability proportional to its area,
// uniform within it; normals are the unit face normals (outward for a CCW mesh). The draws
// come from rng in a fixed order (core/data/random.hpp), so a seed gives the same samples on
// every platform. Throws Error when no face has positive area.
SurfaceSamples sample_surface(const TriangleMesh& mesh, int n, std::mt19937_64& rng);

}  // namespace rayonet

// A triangulated sphere: an icosahedron subdivided `levels` times, vertices pushed onto the
// sphere of `radius` about the origin; 20 * 4^levels triangles, counter-clockwise from outside.
#pragma once

#include "core/geometry/mesh.hpp"

namespace rayonet {

TriangleMesh icosphere(int levels, float radius = 1.0f);

}  // namespace rayonet

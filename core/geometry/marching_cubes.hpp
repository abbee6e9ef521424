// Marching cubes (SPEC.md section 3, step 3) and the composition image probabilities -> mesh.
//
// The surface separates inside samples (value > iso) from the rest. It is topologically
// consistent: on a cube face with two diagonally opposite inside corners (the classic
// ambiguity) the asymptotic decider (Nielson & Hamann, 1991) chooses whether the inside
// corners connect, from the face's four values alone, so both cubes sharing the face agree.
// Per cube the surface is then the set of disks spanned by the boundary loops that those
// face decisions give (no interior tunnels). The per-cube tables are generated from this
// rule rather than copied from Lorensen & Cline (1987), whose classic 15-case table is not
// consistent across faces and leaves holes. Hence, for any field: every edge is shared by
// exactly two faces, vertices are manifold, and faces are counter-clockwise seen from the
// low (outside) side.
//
// Vertices are welded: one per crossed grid edge, placed by linear interpolation. A loop
// that cannot be triangulated without a chord both of whose ends lie on one cube face (such
// a chord could be repeated by the neighbouring cube, giving an edge with four faces) gets one
// extra vertex at its centroid instead.
#pragma once

#include <vector>

#include "core/geometry/frustum.hpp"
#include "core/geometry/grid.hpp"
#include "core/geometry/mesh.hpp"

namespace rayonet {

struct MarchingCubesOptions {
  float iso = 0.2f;             // SPEC threshold on probabilities
  bool pad = true;              // surround the grid with pad_value so every surface closes
  float pad_value = -1e6f;      // the reference's padding
  int num_threads = 0;          // 0: every hardware thread; the output does not depend on it
};

// Vertices come out in grid index coordinates of the (unpadded) input: (i, j, k) with i along
// x. Vertex and face order are fixed (grid scan order), so runs are bitwise identical.
TriangleMesh marching_cubes(const ScalarGrid& grid, const MarchingCubesOptions& options = {});

// Grid index -> camera frame of the input image (SPEC.md section 3, step 3) for an
// nx x ny x nz grid (each >= 2): x = (i / (nx-1) - 0.5) * d_max * 2 / f, y likewise with j and ny,
// z = k / (nz-1) * (d_max - d_min) + d_min.
struct GridToCamera {
  int nx = 256, ny = 256, nz = 128;
  FrustumDepths depths;
  float focal = 2.1875f;  // normalised focal length f of the SPEC camera

  Eigen::Vector3f operator()(const Eigen::Vector3f& index) const;
};
void map_vertices(TriangleMesh& mesh, const GridToCamera& mapping);

// SPEC.md section 3, steps 2 and 3: the S x S x M frustum of probabilities (layout in
// frustum.hpp) -> grid_size x grid_size x M regular grid -> marching cubes at threshold ->
// mesh in the camera frame.
TriangleMesh occupancy_to_mesh(const std::vector<float>& probs, int S, int M, int grid_size = 256,
                               float threshold = 0.2f, const FrustumDepths& depths = {}, float focal = 2.1875f,
                               int num_threads = 0);

}  // namespace rayonet

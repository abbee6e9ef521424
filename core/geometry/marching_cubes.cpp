#include "core/geometry/marching_cubes.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <utility>

#include "core/geometry/parallel.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

// Cube corner c sits at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1). Edge e runs along axis
// e / 4 from corner kEdgeCorner[e]; face f = 2 * axis + side holds the corners whose bit
// `axis` equals `side`.
struct CubeGeometry {
  std::array<int, 12> edge_axis{}, edge_corner{};
  std::array<std::array<int, 8>, 8> edge_between{};  // corner pair -> edge, or -1
  std::array<std::array<int, 4>, 6> face_ccw{};      // counter-clockwise seen from outside
  std::array<std::array<int, 4>, 6> face_sorted{};   // increasing corner index: diagonals 0-3, 1-2
  std::array<std::array<int, 2>, 12> edge_faces{};

  CubeGeometry() {
    for (auto& row : edge_between) row.fill(-1);
    for (int e = 0; e < 12; ++e) {
      const int a = e / 4, b = (a + 1) % 3, c = (a + 2) % 3;
      edge_axis[e] = a;
      edge_corner[e] = ((e & 1) << b) | (((e >> 1) & 1) << c);
      const int c1 = edge_corner[e] | (1 << a);
      edge_between[edge_corner[e]][c1] = edge_between[c1][edge_corner[e]] = e;
      edge_faces[e] = {2 * b + ((edge_corner[e] >> b) & 1), 2 * c + ((edge_corner[e] >> c) & 1)};
    }
    for (int f = 0; f < 6; ++f) {
      const int a = f / 2, side = f % 2, b = (a + 1) % 3, c = (a + 2) % 3;
      // (b, c) = (0,0), (1,0), (1,1), (0,1) turns counter-clockwise about +axis (e_b x e_c = e_a).
      const int bits[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (int m = 0; m < 4; ++m) {
        const int q = side ? m : 3 - m;
        face_ccw[f][m] = (side << a) | (bits[q][0] << b) | (bits[q][1] << c);
      }
      int n = 0;
      for (int corner = 0; corner < 8; ++corner)
        if (((corner >> a) & 1) == side) face_sorted[f][n++] = corner;
    }
  }

  bool share_face(int e1, int e2) const {
    for (int f1 : edge_faces[e1])
      for (int f2 : edge_faces[e2])
        if (f1 == f2) return true;
    return false;
  }
};

const CubeGeometry& geometry() {
  static const CubeGeometry g;
  return g;
}

// Triangles of one cube configuration: indices < 12 are edge vertices, 12 + c is the
// centroid of the edges in centroid_edges[c] (a bit mask).
struct CubeCase {
  std::vector<std::array<std::uint8_t, 3>> triangles;
  std::vector<std::uint16_t> centroid_edges;
};

// The surface in a cube whose inside corners are the bits of `inside`, where ambiguous face f
// connects its two inside corners when bit f of `join` is set.
CubeCase make_case(int inside, int join) {
  const CubeGeometry& g = geometry();
  // next[e]: the loop's edge after e. On each face the loop runs along the boundary of the
  // face's inside region with that region on its left (seen from outside): from the crossing
  // where a counter-clockwise walk leaves the inside to the one where it comes back.
  std::array<int, 12> next;
  next.fill(-1);
  for (int f = 0; f < 6; ++f) {
    const auto& p = g.face_ccw[f];
    std::array<int, 4> leave{}, enter{};
    int crossings = 0;
    for (int m = 0; m < 4; ++m) {
      const bool in0 = (inside >> p[m]) & 1, in1 = (inside >> p[(m + 1) % 4]) & 1;
      leave[m] = in0 && !in1;
      enter[m] = !in0 && in1;
      crossings += leave[m] + enter[m];
    }
    for (int m = 0; m < 4; ++m) {
      if (!leave[m]) continue;
      int to = -1;
      if (crossings == 2) {
        for (int q = 0; q < 4; ++q)
          if (enter[q]) to = q;
      } else {  // 4 crossings: cut off the outside corner after m (join) or the inside one before it
        to = (join >> f) & 1 ? (m + 1) % 4 : (m + 3) % 4;
      }
      const int from_edge = g.edge_between[p[m]][p[(m + 1) % 4]];
      next[from_edge] = g.edge_between[p[to]][p[(to + 1) % 4]];
    }
  }

  CubeCase out;
  std::array<bool, 12> seen{};
  for (int start = 0; start < 12; ++start) {
    if (next[start] < 0 || seen[start]) continue;
    std::vector<int> w;  // the loop, reversed so the faces' normals point to the outside
    for (int e = start; !seen[e]; e = next[e]) {
      seen[e] = true;
      w.insert(w.begin(), e);
    }
    const int n = static_cast<int>(w.size());
    // Interval DP over polygon triangulations using only allowed chords; choice[i][j] = apex.
    auto allowed = [&](int i, int j) { return j == i + 1 || !g.share_face(w[i], w[j]); };
    std::vector<std::vector<int>> choice(n, std::vector<int>(n, -1));
    for (int len = 2; len < n; ++len)
      for (int i = 0; i + len < n; ++i) {
        const int j = i + len;
        for (int k = i + 1; k < j && choice[i][j] < 0; ++k)
          if ((k == i + 1 || (allowed(i, k) && choice[i][k] >= 0)) && (j == k + 1 || (allowed(k, j) && choice[k][j] >= 0)))
            choice[i][j] = k;
      }
    auto tri = [&](int a, int b, int c) {
      out.triangles.push_back({static_cast<std::uint8_t>(a), static_cast<std::uint8_t>(b), static_cast<std::uint8_t>(c)});
    };
    if (choice[0][n - 1] >= 0) {
      std::vector<std::pair<int, int>> todo{{0, n - 1}};
      while (!todo.empty()) {
        const auto [i, j] = todo.back();
        todo.pop_back();
        if (j - i < 2) continue;
        const int k = choice[i][j];
        tri(w[i], w[k], w[j]);
        todo.push_back({i, k});
        todo.push_back({k, j});
      }
    } else {
      const int c = 12 + static_cast<int>(out.centroid_edges.size());
      std::uint16_t mask = 0;
      for (int m = 0; m < n; ++m) {
        tri(c, w[m], w[(m + 1) % n]);
        mask = static_cast<std::uint16_t>(mask | (1u << w[m]));
      }
      out.centroid_edges.push_back(mask);
    }
  }
  return out;
}

struct CaseTable {
  std::vector<CubeCase> cases;           // [inside * 64 + join]
  std::array<std::uint8_t, 256> ambiguous{};  // faces with 4 crossings, per configuration

  CaseTable() : cases(256 * 64) {
    const CubeGeometry& g = geometry();
    for (int inside = 0; inside < 256; ++inside) {
      for (int f = 0; f < 6; ++f) {
        const auto& q = g.face_sorted[f];
        const int b0 = (inside >> q[0]) & 1, b1 = (inside >> q[1]) & 1;
        if (b0 == ((inside >> q[3]) & 1) && b1 == ((inside >> q[2]) & 1) && b0 != b1)
          ambiguous[inside] = static_cast<std::uint8_t>(ambiguous[inside] | (1 << f));
      }
      for (int join = 0; join < 64; ++join)
        if ((join & ~ambiguous[inside]) == 0) cases[inside * 64 + join] = make_case(inside, join);
    }
  }
};

const CaseTable& case_table() {
  static const CaseTable table;
  return table;
}

// The padded grid and the per-cube lookups both passes share.
struct Field {
  int nx, ny, nz, offset;  // offset: padding width, subtracted from output coordinates
  std::vector<float> v;
  float iso;
  std::vector<std::uint8_t> inside_bytes;  // v > iso per point: the scans test these

  std::size_t index(int i, int j, int k) const {
    return i + static_cast<std::size_t>(nx) * (j + static_cast<std::size_t>(ny) * k);
  }
  float at(int i, int j, int k) const { return v[index(i, j, k)]; }
  bool in(int i, int j, int k) const { return inside_bytes[index(i, j, k)] != 0; }
  // The edge from point (i, j, k) along axis stays inside the grid.
  bool has_edge(int i, int j, int k, int axis) const {
    return axis == 0 ? i + 1 < nx : axis == 1 ? j + 1 < ny : k + 1 < nz;
  }
  bool crossed(int i, int j, int k, int axis) const {
    return in(i, j, k) != in(i + (axis == 0), j + (axis == 1), k + (axis == 2));
  }
  // Rows j and j + 1 of layers k and k + 1 all on one side: no crossed edge starts in row
  // (j, k) and no cube of it holds a triangle (checked without branches, so it vectorises).
  bool rows_uniform(int j, int k) const {
    if (j + 1 >= ny || k + 1 >= nz) return false;
    const std::size_t sj = static_cast<std::size_t>(nx), sk = sj * ny;
    const std::uint8_t* r = inside_bytes.data() + index(0, j, k);
    std::uint8_t any = 0, all = 1;
    for (const std::uint8_t* row : {r, r + sj, r + sk, r + sk + sj})
      for (int i = 0; i < nx; ++i) {
        any |= row[i];
        all &= row[i];
      }
    return any == all;
  }
  // The cube (i, j, k) has all eight corners on one side: no triangles, no centroid.
  bool uniform(int i, int j, int k) const {
    const std::size_t p = index(i, j, k), sj = static_cast<std::size_t>(nx), sk = sj * ny;
    const std::uint8_t* b = inside_bytes.data();
    const int sum = b[p] + b[p + 1] + b[p + sj] + b[p + sj + 1] + b[p + sk] + b[p + sk + 1] + b[p + sk + sj] +
                    b[p + sk + sj + 1];
    return sum == 0 || sum == 8;
  }
  Eigen::Vector3f edge_point(int i, int j, int k, int axis) const {
    const float v0 = at(i, j, k), v1 = at(i + (axis == 0), j + (axis == 1), k + (axis == 2));
    Eigen::Vector3f p(static_cast<float>(i - offset), static_cast<float>(j - offset), static_cast<float>(k - offset));
    p[axis] += (iso - v0) / (v1 - v0);
    return p;
  }
  // The table entry for cube (i, j, k): configuration and, per ambiguous face, the asymptotic
  // decider, evaluated from the face's corners in increasing index order so that both cubes
  // sharing a face compute it bitwise identically.
  const CubeCase& cube_case(int i, int j, int k, std::array<float, 8>& corner) const {
    int inside = 0;
    for (int c = 0; c < 8; ++c) {
      corner[c] = at(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
      inside |= (corner[c] > iso) << c;
    }
    const CaseTable& table = case_table();
    int join = 0;
    if (table.ambiguous[inside]) {
      for (int f = 0; f < 6; ++f) {
        if (!((table.ambiguous[inside] >> f) & 1)) continue;
        const auto& q = geometry().face_sorted[f];
        const float f0 = corner[q[0]] - iso, f1 = corner[q[1]] - iso, f2 = corner[q[2]] - iso, f3 = corner[q[3]] - iso;
        const float det = f0 * f3 - f1 * f2, denom = f0 + f3 - f1 - f2;  // saddle value = det / denom
        if (det != 0 && (det > 0) == (denom > 0)) join |= 1 << f;
      }
    }
    return table.cases[inside * 64 + join];
  }
};

// The grid with `options.pad` layers of pad_value around it, and its inside bytes.
Field padded_field(const ScalarGrid& grid, const MarchingCubesOptions& options) {
  const int pad = options.pad ? 1 : 0;
  Field field{grid.nx + 2 * pad, grid.ny + 2 * pad, grid.nz + 2 * pad, pad, {}, options.iso, {}};
  if (field.nx < 2 || field.ny < 2 || field.nz < 2) return field;
  const std::size_t points = static_cast<std::size_t>(field.nx) * field.ny * field.nz;
  field.v.assign(points, options.pad_value);
  field.inside_bytes.assign(points, options.pad_value > options.iso);
  parallel_chunks(grid.nz, options.num_threads, [&](int, int k0, int k1) {
    for (int k = k0; k < k1; ++k)
      for (int j = 0; j < grid.ny; ++j) {
        const float* src = &grid.values[grid.index(0, j, k)];
        const std::size_t dst = field.index(pad, j + pad, k + pad);
        for (int i = 0; i < grid.nx; ++i) {
          field.v[dst + i] = src[i];
          field.inside_bytes[dst + i] = src[i] > options.iso;
        }
      }
  });
  return field;
}

// Where each point layer's vertices start in the mesh: vertex ids follow layer by layer, edges
// in scan order (j, i, axis), then centroids in cube scan order.
struct LayerVertices {
  std::vector<std::size_t> edges;  // [nz]: crossed edges starting in layer k
  std::vector<std::size_t> base;   // [nz + 1]: first vertex id of layer k; base[nz] is the total
};

// Pass 1: per point layer k, the crossed edges starting there and the centroid vertices of
// the cubes starting there.
LayerVertices count_vertices(const Field& field, int num_threads) {
  const int nx = field.nx, ny = field.ny, nz = field.nz;
  std::vector<std::size_t> edge_count(nz, 0), vertex_count(nz, 0);
  parallel_chunks(nz, num_threads, [&](int, int k0, int k1) {
    std::array<float, 8> corner;
    for (int k = k0; k < k1; ++k) {
      std::size_t edges = 0, centroids = 0;
      for (int j = 0; j < ny; ++j) {
        if (field.rows_uniform(j, k)) continue;
        for (int i = 0; i < nx; ++i) {
          for (int a = 0; a < 3; ++a) edges += field.has_edge(i, j, k, a) && field.crossed(i, j, k, a);
          if (i + 1 < nx && j + 1 < ny && k + 1 < nz && !field.uniform(i, j, k))
            centroids += field.cube_case(i, j, k, corner).centroid_edges.size();
        }
      }
      edge_count[k] = edges;
      vertex_count[k] = edges + centroids;
    }
  });
  std::vector<std::size_t> base(nz + 1, 0);
  for (int k = 0; k < nz; ++k) base[k + 1] = base[k] + vertex_count[k];
  return {std::move(edge_count), std::move(base)};
}

// Numbers the crossed edges of point layer k from `first` into ids (slot (j * nx + i) * 3 +
// axis) and, when `write`, puts their vertices into the mesh.
void number_layer_edges(const Field& field, int k, std::size_t first, bool write, std::vector<int>& ids,
                        TriangleMesh& mesh) {
  std::size_t id = first;
  for (int j = 0; j < field.ny; ++j) {
    if (field.rows_uniform(j, k)) continue;
    for (int i = 0; i < field.nx; ++i)
      for (int a = 0; a < 3; ++a) {
        const std::size_t slot = (static_cast<std::size_t>(j) * field.nx + i) * 3 + a;
        if (!field.has_edge(i, j, k, a) || !field.crossed(i, j, k, a)) continue;
        ids[slot] = static_cast<int>(id);
        if (write) mesh.vertices[id] = field.edge_point(i, j, k, a);
        ++id;
      }
  }
}

// The triangles of cube (i, j, k) into faces, its centroid vertices written from centroid_id
// on; lo and hi hold the edge ids of point layers k and k + 1.
void emit_cube(const Field& field, const CubeCase& cube, int i, int j, int k, const std::vector<int>& lo,
               const std::vector<int>& hi, std::size_t& centroid_id, TriangleMesh& mesh,
               std::vector<Eigen::Vector3i>& faces) {
  const CubeGeometry& g = geometry();
  std::array<int, 16> vid{};
  for (int e = 0; e < 12; ++e) {
    const int c = g.edge_corner[e];
    const std::vector<int>& ids = (c >> 2) & 1 ? hi : lo;
    vid[e] = ids[(static_cast<std::size_t>(j + ((c >> 1) & 1)) * field.nx + i + (c & 1)) * 3 + g.edge_axis[e]];
  }
  for (std::size_t c = 0; c < cube.centroid_edges.size(); ++c) {
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    int n = 0;
    for (int e = 0; e < 12; ++e) {
      if (!((cube.centroid_edges[c] >> e) & 1)) continue;
      const int q = g.edge_corner[e];
      sum += field.edge_point(i + (q & 1), j + ((q >> 1) & 1), k + ((q >> 2) & 1), g.edge_axis[e]);
      ++n;
    }
    mesh.vertices[centroid_id] = sum / static_cast<float>(n);
    vid[12 + c] = static_cast<int>(centroid_id++);
  }
  for (const auto& tri : cube.triangles) faces.emplace_back(vid[tri[0]], vid[tri[1]], vid[tri[2]]);
}

// Pass 2: each thread numbers the edges of two point layers at a time, writes the vertices
// of its own layers, and emits the faces of its cube layers; the faces are joined in thread
// order.
void emit_layers(const Field& field, const LayerVertices& layers, int num_threads, TriangleMesh& mesh) {
  const int nx = field.nx, ny = field.ny, nz = field.nz;
  mesh.vertices.resize(layers.base[nz]);
  std::vector<std::vector<Eigen::Vector3i>> faces(resolve_threads(num_threads, nz));
  parallel_chunks(nz, num_threads, [&](int t, int k0, int k1) {
    const std::size_t layer = static_cast<std::size_t>(nx) * ny * 3;
    std::vector<int> lo(layer, -1), hi(layer, -1);
    std::array<float, 8> corner;
    if (k0 < k1) number_layer_edges(field, k0, layers.base[k0], true, lo, mesh);
    for (int k = k0; k < k1 && k + 1 < nz; ++k) {
      number_layer_edges(field, k + 1, layers.base[k + 1], k + 1 < k1, hi, mesh);
      std::size_t centroid_id = layers.base[k] + layers.edges[k];
      for (int j = 0; j + 1 < ny; ++j) {
        if (field.rows_uniform(j, k)) continue;
        for (int i = 0; i + 1 < nx; ++i) {
          if (field.uniform(i, j, k)) continue;
          const CubeCase& cube = field.cube_case(i, j, k, corner);
          if (!cube.triangles.empty()) emit_cube(field, cube, i, j, k, lo, hi, centroid_id, mesh, faces[t]);
        }
      }
      std::swap(lo, hi);
    }
  });
  for (const auto& part : faces) mesh.faces.insert(mesh.faces.end(), part.begin(), part.end());
}

}  // namespace

TriangleMesh marching_cubes(const ScalarGrid& grid, const MarchingCubesOptions& options) {
  if (grid.nx < 1 || grid.ny < 1 || grid.nz < 1 ||
      grid.values.size() != static_cast<std::size_t>(grid.nx) * grid.ny * grid.nz)
    throw Error("marching_cubes: grid " + std::to_string(grid.nx) + " x " + std::to_string(grid.ny) + " x " +
                std::to_string(grid.nz) + " holds " + std::to_string(grid.values.size()) + " values");
  const Field field = padded_field(grid, options);
  if (field.nx < 2 || field.ny < 2 || field.nz < 2) return {};
  case_table();  // build the tables before the threads need them
  TriangleMesh mesh;
  emit_layers(field, count_vertices(field, options.num_threads), options.num_threads, mesh);
  return mesh;
}

Eigen::Vector3f GridToCamera::operator()(const Eigen::Vector3f& index) const {
  const float extent = depths.d_max * 2.0f / focal;
  return {(index.x() / (nx - 1) - 0.5f) * extent, (index.y() / (ny - 1) - 0.5f) * extent,
          index.z() / (nz - 1) * (depths.d_max - depths.d_min) + depths.d_min};
}

void map_vertices(TriangleMesh& mesh, const GridToCamera& mapping) {
  for (Eigen::Vector3f& p : mesh.vertices) p = mapping(p);
}

TriangleMesh occupancy_to_mesh(const std::vector<float>& probs, int S, int M, int grid_size, float threshold,
                               const FrustumDepths& depths, float focal, int num_threads) {
  const ScalarGrid grid = frustum_to_grid(probs, S, M, grid_size, grid_size, depths, num_threads);
  MarchingCubesOptions options;
  options.iso = threshold;
  options.num_threads = num_threads;
  TriangleMesh mesh = marching_cubes(grid, options);
  map_vertices(mesh, {grid_size, grid_size, M, depths, focal});
  return mesh;
}

}  // namespace rayonet

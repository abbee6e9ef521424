// A dense scalar field on a regular grid of nx x ny x nz samples, x fastest:
// value(i, j, k) = values[i + nx * (j + ny * k)]. Marching cubes reads it; the frustum
// resampling writes it.
#pragma once

#include <cstddef>
#include <vector>

namespace rayonet {

struct ScalarGrid {
  int nx = 0, ny = 0, nz = 0;
  std::vector<float> values;

  ScalarGrid() = default;
  ScalarGrid(int x, int y, int z, float fill = 0.0f)
      : nx(x), ny(y), nz(z), values(static_cast<std::size_t>(x) * y * z, fill) {}

  std::size_t index(int i, int j, int k) const {
    return static_cast<std::size_t>(i) + static_cast<std::size_t>(nx) * (j + static_cast<std::size_t>(ny) * k);
  }
  float& operator()(int i, int j, int k) { return values[index(i, j, k)]; }
  float operator()(int i, int j, int k) const { return values[index(i, j, k)]; }
};

}  // namespace rayonet

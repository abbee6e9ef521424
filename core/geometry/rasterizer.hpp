// A z-buffer triangle rasteriser on the host: draws a TriangleMesh seen by a Camera as a
// shaded RGB image, with its depth map and coverage. Used for previews and visual checks of
// reconstructions, so it favours being exact and simple over being fast.
//
// Conventions:
// - Geometry goes to the camera frame as X_cam = R X + t (OpenCV axes), then to pixels with K.
// - Pixel (x, y) covers [x, x + 1) x [y, y + 1) in the K convention, so its centre is
//   (x + 0.5, y + 0.5): a point that Camera::project maps to (68.5, 68.5) lies at the centre of
//   pixel (68, 68). With supersampling n, pixel (x, y) holds n x n samples at
//   (x + (i + 0.5) / n, y + (j + 0.5) / n).
// - A sample is covered when it lies inside a triangle or on an edge owned by it (the top-left
//   rule), so triangles sharing an edge neither leave gaps nor draw a sample twice.
// - Depth is camera z (not distance along the ray), interpolated perspective-correctly (1 / z is
//   affine in screen space). Triangles are clipped to z >= near before projection, so nothing
//   behind the camera is drawn.
// - Shading is flat Lambert from a directional light plus ambient, with the face normal given
//   by the counter-clockwise winding (mesh.hpp) and R a proper rotation.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "core/geometry/camera.hpp"
#include "core/geometry/mesh.hpp"
#include "core/io/image.hpp"

namespace rayonet {

struct RenderOptions {
  Eigen::Vector3f color{0.62f, 0.68f, 0.78f};     // the object's constant RGB albedo
  // When set, the albedo of face f at object point p (each sample's own point, for textures)
  // instead of `color`.
  std::function<Eigen::Vector3f(int face, const Eigen::Vector3f& p)> albedo;
  Eigen::Vector3f background{1.0f, 1.0f, 1.0f};   // white
  // Direction towards the light in camera coordinates (normalised internally). The default is
  // behind the camera, a little above and to the left, so faces turned to the viewer are lit
  // and the object's relief still shows.
  Eigen::Vector3f light_direction{-0.3f, -0.5f, -1.0f};
  float ambient = 0.3f;    // intensity = ambient + (1 - ambient) * max(0, n . l)
  float near = 0.01f;      // near plane (camera z): geometry at z < near is clipped away
  int supersampling = 2;   // samples per pixel along each axis; 1 = one sample at the pixel centre
  // true: a face seen from behind (open meshes, wrong windings) is drawn with its normal
  // flipped towards the viewer; false: such faces are culled.
  bool two_sided = true;
};

struct Render {
  Image image;                // camera.width x camera.height, background where nothing is drawn
  std::vector<float> depth;   // row-major per pixel: nearest camera z over its samples, +inf if none
  std::vector<float> coverage;  // row-major per pixel: fraction of its samples covered, in [0, 1]

  bool covered(int x, int y) const { return coverage[static_cast<std::size_t>(y) * image.width + x] > 0.0f; }
};

// Renders `mesh` (object coordinates) with `camera`. Error on invalid options (supersampling
// < 1, near <= 0, ambient outside [0, 1]), an empty image size or face indices out of range.
Render render_mesh(const TriangleMesh& mesh, const Camera& camera, const RenderOptions& options = {});

}  // namespace rayonet

// A quick look at a mesh: a few rendered views side by side in one image, for
// `rayonet reconstruct --preview`.
#pragma once

#include <string>
#include <vector>

#include "core/geometry/camera.hpp"
#include "core/geometry/mesh.hpp"
#include "core/geometry/rasterizer.hpp"
#include "core/io/image.hpp"

namespace rayonet {

struct PreviewOptions {
  // One view per angle: the object turned by this many degrees about the image's vertical axis
  // through the centre of its bounding box. 0 is the view from `camera` itself (for a
  // reconstruction, the input image's view); the default adds a side and a back view.
  std::vector<double> yaw_degrees{0.0, 90.0, 180.0};
  int scale = 2;  // each view is rendered at scale x the camera's image size (K scaled to match)
  RenderOptions render;
};

// The views, left to right, in one (n * scale * width) x (scale * height) image. An empty mesh
// gives white views. Error when yaw_degrees is empty or scale < 1.
Image render_preview(const TriangleMesh& mesh, const Camera& camera, const PreviewOptions& options = {});

// render_preview written to `path` (PNG or JPEG by extension, atomically).
void write_preview(const std::string& path, const TriangleMesh& mesh, const Camera& camera,
                   const PreviewOptions& options = {});

}  // namespace rayonet

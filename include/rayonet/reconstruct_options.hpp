// The settings of one reconstruction (SPEC.md section 3), shared by the public API
// (rayonet/rayonet.hpp) and the library's own core/inference/reconstruct.hpp.
#pragma once

namespace rayonet {

// How the object is separated from a photo's background before the network sees it (renders
// on white need nothing): OpenCV GrabCut seeded by a rectangle 5% inside the image, or by a
// 5% border frame taken as background. The object is then centred in a square input, its
// bounding box filling the share it has in the training renders.
enum class Cutout { None, Rect, Border };

struct ReconstructOptions {
  int resolution = 128;    // S: S x S rays, u, v = linspace(0, 1, S)
  int grid_size = 256;     // the regular grid is grid_size x grid_size x M
  float threshold = 0.2f;  // on probabilities
  int ray_batch = 4096;    // rays per network pass (their activations stay in the L3 cache)
  float scale = 0.0f;      // s; 0 takes the config's default (the camera is unknown)
  Cutout cutout = Cutout::None;
  // Skip the products of zero activations (exact; false multiplies them too, for timing).
  bool skip_zero_activations = true;
};

}  // namespace rayonet

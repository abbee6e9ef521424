// Reading what evaluation needs from a prepared object's folder (docs/DATASET_FORMAT.md):
// ground truth from points.safetensors and surface.safetensors, a view's camera from
// cameras.safetensors, and the path of its image. Every error is an Error naming the file.
#pragma once

#include <string>

#include "core/eval/metrics.hpp"
#include "core/geometry/camera.hpp"

namespace rayonet {

// Uniform points with unpacked occupancies, and the surface points with normals.
GroundTruth load_ground_truth(const std::string& object_dir);

// The SPEC camera with view `view`'s R and t (X_cam = R X_obj + t). Error when the file has
// fewer views.
Camera load_view_camera(const std::string& object_dir, int view);

// object_dir/images/NN.png (two or more digits).
std::string view_image_path(const std::string& object_dir, int view);

}  // namespace rayonet

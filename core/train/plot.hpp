// Training curves as a PNG (run/curves.png): the training loss (per logged record) and the
// validation loss against the step on the left (log scale: the first steps' loss is many
// times the rest), the validation ray IoU on the right. OpenCV
// draws; the file is written atomically.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace rayonet {

void plot_training_curves(const std::vector<nlohmann::json>& records, const std::string& png_path);

}  // namespace rayonet

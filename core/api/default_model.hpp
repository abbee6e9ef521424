// Where the bundled model is found when no model is named (rayonet::default_model_path in
// include/rayonet/rayonet.hpp).
#pragma once

#include <string>
#include <vector>

namespace rayonet {

inline constexpr const char* kDefaultModelFile = "rayonet-demo.safetensors";

// The folders searched for kDefaultModelFile, in order: the running binary's folder and its
// ../share/rayonet/models, the install prefix's share/rayonet/models, the source tree's models/.
std::vector<std::string> default_model_dirs();

// $RAYONET_MODEL when set (an Error when that file does not exist), else the first of dirs
// holding kDefaultModelFile; an Error listing every place looked at when none does.
std::string find_default_model(const std::vector<std::string>& dirs);

}  // namespace rayonet

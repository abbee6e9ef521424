// The bundled model's lookup. RAYONET_INSTALL_MODEL_DIR and RAYONET_SOURCE_MODEL_DIR are
// compiled into this file only (CMakeLists.txt): the install prefix configured at build time,
// and the source tree for runs from the build tree.
#include "core/api/default_model.hpp"

#include <cstdlib>
#include <filesystem>
#include <system_error>

#include "rayonet/rayonet.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace fs = std::filesystem;

std::vector<std::string> default_model_dirs() {
  std::vector<std::string> dirs;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    dirs.push_back(exe.parent_path().string());
    dirs.push_back((exe.parent_path().parent_path() / "share" / "rayonet" / "models").string());
  }
  dirs.emplace_back(RAYONET_INSTALL_MODEL_DIR);
  dirs.emplace_back(RAYONET_SOURCE_MODEL_DIR);
  return dirs;
}

std::string find_default_model(const std::vector<std::string>& dirs) {
  if (const char* env = std::getenv("RAYONET_MODEL"); env && *env) {
    if (!fs::is_regular_file(env)) throw Error("RAYONET_MODEL names '" + std::string(env) + "', which is not a file");
    return env;
  }
  std::string looked;
  for (const std::string& dir : dirs) {
    const fs::path candidate = fs::path(dir) / kDefaultModelFile;
    if (fs::is_regular_file(candidate)) return candidate.string();
    looked += "\n  " + candidate.string();
  }
  throw Error(std::string("no model given and the bundled model ") + kDefaultModelFile +
              " was not found; pass a model or set RAYONET_MODEL. Looked at:" + looked);
}

std::string default_model_path(const std::vector<std::string>& first_dirs) {
  std::vector<std::string> dirs = first_dirs;
  for (std::string& dir : default_model_dirs()) dirs.push_back(std::move(dir));
  return find_default_model(dirs);
}

}  // namespace rayonet

#include "runtime/tuning_file.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "rayonet/version.hpp"
#include "runtime/error.hpp"
#include "runtime/hash.hpp"

namespace rayonet {

namespace fs = std::filesystem;

std::string tuning_file_path(const DeviceInfo& device) {
  std::uint64_t h = fnv1a64(device.name);
  h = fnv1a64("|" + device.driver_version + "|", h);
  h = fnv1a64(RAYONET_VERSION, h);
  return (fs::path(cache_dir()) / "tuning" / ("tuning-" + hex64(h) + ".json")).string();
}

DeviceProfile read_tuning_file(const std::string& path, const DeviceInfo& device) {
  const std::string where = "tuning file " + path;
  const std::string text = read_profile_text(path, where);
  DeviceProfile p = parse_profile_json(text, device, where, {"device", "driver_version", "rayonet_version", "results"});
  // The name is a hash: the fields say whose file it really is.
  const nlohmann::json j = nlohmann::json::parse(text);
  const auto require_field = [&](const char* key, const std::string& expected) {
    if (!j.contains(key) || !j[key].is_string())
      throw Error(where + ": no \"" + key + "\" string (expected \"" + expected + "\")");
    if (j[key].get<std::string>() != expected)
      throw Error(where + ": written for " + key + " \"" + j[key].get<std::string>() + "\", this one is \"" +
                  expected + "\"");
  };
  require_field("device", device.name);
  require_field("driver_version", device.driver_version);
  require_field("rayonet_version", RAYONET_VERSION);
  p.origin = "tuning file " + path;
  return p;
}

std::string write_tuning_file(const DeviceInfo& device, const DeviceProfile& profile, const nlohmann::json& results) {
  const std::string path = tuning_file_path(device);
  nlohmann::json parameters = nlohmann::json::object();
  for (const auto& [name, value] : profile.parameters()) parameters[name] = value;
  const nlohmann::json j = {{"device", device.name},        {"driver_version", device.driver_version},
                            {"rayonet_version", RAYONET_VERSION}, {"class", profile.device_class},
                            {"parameters", parameters},       {"results", results}};
  const std::string text = j.dump(2) + "\n";

  std::error_code ec;
  fs::create_directories(fs::path(path).parent_path(), ec);
  if (ec) throw Error("tuning file " + path + ": cannot create its folder (" + ec.message() + ")");
  const std::string tmp = path + ".tmp." + std::to_string(getpid());
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error("tuning file " + path + ": cannot write " + tmp);
  bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  ok = (std::fflush(f) == 0) && ok;
  ok = (fsync(fileno(f)) == 0) && ok;
  ok = (std::fclose(f) == 0) && ok;
  if (ok) fs::rename(tmp, path, ec);
  if (!ok || ec) {
    fs::remove(tmp, ec);
    throw Error("tuning file " + path + ": writing it failed");
  }
  return path;
}

}  // namespace rayonet

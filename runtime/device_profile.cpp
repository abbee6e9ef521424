#include "runtime/device_profile.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "runtime/error.hpp"
#include "runtime/tuning_file.hpp"

namespace rayonet {

namespace {

struct Parameter {
  const char* name;
  int DeviceProfile::*member;
};

constexpr Parameter kParameters[] = {
    {"gemm_local", &DeviceProfile::gemm_local},
    {"gemm_mwg", &DeviceProfile::gemm_mwg},
    {"gemm_nwg", &DeviceProfile::gemm_nwg},
    {"gemm_kwg", &DeviceProfile::gemm_kwg},
    {"gemm_mdimc", &DeviceProfile::gemm_mdimc},
    {"gemm_ndimc", &DeviceProfile::gemm_ndimc},
    {"gemm_panel_group_max_k", &DeviceProfile::gemm_panel_group_max_k},
    {"gemm_panel_group_min_b_kib", &DeviceProfile::gemm_panel_group_min_b_kib},
    {"gemm_pass_rows", &DeviceProfile::gemm_pass_rows},
    {"conv_winograd_min_channels", &DeviceProfile::conv_winograd_min_channels},
    {"conv_winograd_weight_grad_min_channels", &DeviceProfile::conv_winograd_weight_grad_min_channels},
    {"conv_winograd_min_tiles", &DeviceProfile::conv_winograd_min_tiles},
    {"conv_winograd4_min_channels", &DeviceProfile::conv_winograd4_min_channels},
    {"conv_winograd4_min_tiles", &DeviceProfile::conv_winograd4_min_tiles},
    {"conv_winograd4_min_tiles_per_call", &DeviceProfile::conv_winograd4_min_tiles_per_call},
    {"streaming_store_min_kib", &DeviceProfile::streaming_store_min_kib},
    {"norm_vec", &DeviceProfile::norm_vec},
    {"norm_rows_per_item", &DeviceProfile::norm_rows_per_item},
    {"norm_tile", &DeviceProfile::norm_tile},
    {"norm_local", &DeviceProfile::norm_local},
    {"reduce_lanes", &DeviceProfile::reduce_lanes},
    {"reduce_vec", &DeviceProfile::reduce_vec},
    {"reduce_rows_local", &DeviceProfile::reduce_rows_local},
    {"reduce_group", &DeviceProfile::reduce_group},
    {"pool_row_kernels", &DeviceProfile::pool_row_kernels},
    {"pointwise_local", &DeviceProfile::pointwise_local},
    {"sample_local", &DeviceProfile::sample_local},
    {"sample_rays_local", &DeviceProfile::sample_rays_local},
    {"adam_local", &DeviceProfile::adam_local},
};

bool is_vector_width(int v) { return v == 1 || v == 2 || v == 4 || v == 8 || v == 16; }

DeviceProfile profile_for_class(const std::string& device_class, const DeviceInfo& device, const std::string& where) {
  if (device_class == "cpu") return cpu_profile(device);
  if (device_class == "gpu") return gpu_profile(device);
  throw Error(where + ": unknown device class '" + device_class + "' (expected cpu or gpu)");
}

}  // namespace

std::vector<std::pair<std::string, int>> DeviceProfile::parameters() const {
  std::vector<std::pair<std::string, int>> out;
  for (const Parameter& p : kParameters) out.emplace_back(p.name, this->*p.member);
  return out;
}

void DeviceProfile::set(const std::string& name, int value) {
  for (const Parameter& p : kParameters)
    if (name == p.name) {
      this->*p.member = value;
      return;
    }
  throw Error("device profile: unknown parameter '" + name + "'");
}

void DeviceProfile::check(const DeviceInfo& device, const std::string& where) const {
  const auto require = [&](bool ok, const std::string& what) {
    if (!ok) throw Error(where + ": " + what);
  };
  for (const auto& [name, value] : parameters()) require(value >= 0, name + " is negative");
  require(gemm_local == 0 || gemm_local == 1, "gemm_local must be 0 or 1");
  require(pool_row_kernels == 0 || pool_row_kernels == 1, "pool_row_kernels must be 0 or 1");
  require(gemm_pass_rows == 1 || gemm_pass_rows == 2 || gemm_pass_rows == 4 || gemm_pass_rows == 8,
          "gemm_pass_rows must be 1, 2, 4 or 8");
  require(gemm_mdimc > 0 && gemm_ndimc > 0 && gemm_kwg > 0, "gemm_mdimc, gemm_ndimc and gemm_kwg must be positive");
  require(gemm_mwg > 0 && gemm_mwg % gemm_mdimc == 0, "gemm_mwg must be a positive multiple of gemm_mdimc");
  require(gemm_nwg > 0 && gemm_nwg % gemm_ndimc == 0, "gemm_nwg must be a positive multiple of gemm_ndimc");
  require(is_vector_width(norm_vec) && is_vector_width(reduce_vec), "norm_vec and reduce_vec must be 1, 2, 4, 8 or 16");
  require(norm_rows_per_item > 0, "norm_rows_per_item must be positive");
  const std::size_t max_group = device.max_work_group_size;
  const auto fits = [&](std::size_t items) { return items > 0 && (max_group == 0 || items <= max_group); };
  const std::string limit = " (the device allows " + std::to_string(max_group) + " work-items per group)";
  if (gemm_local)
    require(fits(static_cast<std::size_t>(gemm_mdimc) * static_cast<std::size_t>(gemm_ndimc)),
            "gemm work-groups of " + std::to_string(gemm_mdimc * gemm_ndimc) + " work-items are too large" + limit);
  require(fits(static_cast<std::size_t>(norm_tile) * static_cast<std::size_t>(norm_tile)) && fits(norm_local),
          "norm_tile^2 and norm_local must lie in [1, max work-group size]" + limit);
  require(fits(reduce_lanes) && fits(static_cast<std::size_t>(reduce_rows_local) * reduce_rows_local),
          "reduce_lanes and reduce_rows_local^2 must lie in [1, max work-group size]" + limit);
  require(reduce_group == 0 || reduce_group == 1, "reduce_group must be 0 or 1");
  if (reduce_group) {  // the tree halves the group each step; (count, mean, M2) per work-item in __local memory
    const std::uint64_t reduce_bytes = 3 * static_cast<std::uint64_t>(reduce_lanes) * sizeof(float);
    require((reduce_lanes & (reduce_lanes - 1)) == 0, "reduce_group needs reduce_lanes to be a power of two, got " +
                                                          std::to_string(reduce_lanes));
    require(device.local_mem_bytes == 0 || reduce_bytes <= device.local_mem_bytes,
            "reduce groups take " + std::to_string(reduce_bytes) + " bytes of __local memory, the device has " +
                std::to_string(device.local_mem_bytes));
  }
  require(fits(pointwise_local) && fits(sample_local) && fits(sample_rays_local) && fits(adam_local),
          "pointwise_local, sample_local, sample_rays_local and adam_local must lie in [1, max work-group size]" +
              limit);
  const std::uint64_t tile_bytes = static_cast<std::uint64_t>(gemm_kwg) * (gemm_mwg + gemm_nwg) * sizeof(float);
  if (gemm_local)
    require(device.local_mem_bytes == 0 || tile_bytes <= device.local_mem_bytes,
            "gemm tiles take " + std::to_string(tile_bytes) + " bytes of __local memory, the device has " +
                std::to_string(device.local_mem_bytes));
}

DeviceProfile cpu_profile(const DeviceInfo& device) {
  DeviceProfile p;
  p.device_class = "cpu";
  if (device.native_float_vector_width != 0 && device.native_float_vector_width < 16) p.gemm_pass_rows = 2;
  return p;
}

DeviceProfile gpu_profile(const DeviceInfo& device) {
  DeviceProfile p;
  p.device_class = "gpu";
  p.gemm_local = 1;
  // Products with masks still run gemm_tiled; its groups stay along N here (not measured on a GPU).
  p.gemm_panel_group_max_k = p.gemm_panel_group_min_b_kib = 0;
  // 16 x 16 groups computing 64 x 64 tiles (4 x 4 per work-item) with K in steps of 16: 8 KiB
  // of __local memory. Smaller devices get 8 x 8 groups and 32 x 32 tiles (4 KiB).
  const bool small = (device.max_work_group_size != 0 && device.max_work_group_size < 256) ||
                     (device.local_mem_bytes != 0 && device.local_mem_bytes < 16 * 1024);
  const int dim = small ? 8 : 16;
  p.gemm_mdimc = p.gemm_ndimc = dim;
  p.gemm_mwg = p.gemm_nwg = 4 * dim;
  p.gemm_kwg = 16;
  // GPUs want many short work-items with narrow loads rather than few long ones.
  p.norm_vec = 4;
  p.norm_rows_per_item = 16;
  p.reduce_vec = 4;
  p.reduce_group = 1;  // the merge would otherwise combine 64 partials per block of images
  p.sample_rays_local = 64;
  p.pool_row_kernels = 0;
  if (device.max_work_group_size != 0) {  // one-dimensional groups no larger than the device allows
    const int most = static_cast<int>(std::min<std::size_t>(device.max_work_group_size, 256));
    for (int* local : {&p.pointwise_local, &p.adam_local, &p.sample_local, &p.sample_rays_local})
      *local = std::min(*local, most);
  }
  return p;
}

DeviceProfile parse_profile_json(const std::string& text, const DeviceInfo& device, const std::string& where,
                                 const std::vector<std::string>& other_keys) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(where + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("class") || !j["class"].is_string())
    throw Error(where + ": expected an object with a \"class\" string (cpu or gpu)");
  for (const auto& [key, value] : j.items())
    if (key != "class" && key != "parameters" &&
        std::find(other_keys.begin(), other_keys.end(), key) == other_keys.end())
      throw Error(where + ": unknown key '" + key + "'");
  DeviceProfile p = profile_for_class(j["class"].get<std::string>(), device, where);
  if (j.contains("parameters")) {
    const auto& params = j["parameters"];
    if (!params.is_object()) throw Error(where + ": \"parameters\" must be an object of integers");
    for (const auto& [key, value] : params.items()) {
      if (!value.is_number_integer() || value.get<long long>() < 0 ||
          value.get<long long>() > std::numeric_limits<int>::max())
        throw Error(where + ": parameter '" + key + "' must be a non-negative integer");
      try {
        p.set(key, value.get<int>());
      } catch (const Error&) {
        throw Error(where + ": unknown parameter '" + key + "'");
      }
    }
  }
  p.check(device, where);
  return p;
}

std::string read_profile_text(const std::string& path, const std::string& where) {
  std::ifstream in(path);
  if (!in) throw Error(where + ": cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

DeviceProfile read_profile_file(const std::string& path, const DeviceInfo& device) {
  const std::string where = "device profile file " + path;
  DeviceProfile p = parse_profile_json(read_profile_text(path, where), device, where);
  p.origin = "file " + path;
  return p;
}

DeviceProfile untuned_profile(const DeviceInfo& device) {
  const char* env = std::getenv("RAYONET_DEVICE_PROFILE");
  const std::string forced = env ? env : "";
  if (forced.empty()) {
    DeviceProfile p = device.is_gpu ? gpu_profile(device) : cpu_profile(device);
    p.origin = "device type";
    return p;
  }
  if (forced != "cpu" && forced != "gpu") return read_profile_file(forced, device);
  DeviceProfile p = profile_for_class(forced, device, "RAYONET_DEVICE_PROFILE");
  p.origin = "RAYONET_DEVICE_PROFILE=" + forced;
  p.check(device, "RAYONET_DEVICE_PROFILE=" + forced + " on " + device.name);
  return p;
}

DeviceProfile choose_profile(const DeviceInfo& device) {
  const char* env = std::getenv("RAYONET_DEVICE_PROFILE");
  if (env && *env) return untuned_profile(device);  // a forced profile wins over tuning
  const std::string path = tuning_file_path(device);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return untuned_profile(device);
  try {
    return read_tuning_file(path, device);
  } catch (const Error& e) {
    // A broken tuning file costs speed, not correctness: say so and run untuned.
    static std::mutex mutex;
    static std::set<std::string> warned;
    const std::lock_guard<std::mutex> lock(mutex);
    if (warned.insert(path).second)
      std::fprintf(stderr, "rayonet: warning: %s; using the untuned profile (run `rayonet tune` to rewrite it)\n",
                   e.what());
    return untuned_profile(device);
  }
}

}  // namespace rayonet

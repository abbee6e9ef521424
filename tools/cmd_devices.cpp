// rayonet devices [--json]: every OpenCL platform and device, which one rayonet would use, and
// the device profile (kernel parameters) rayonet would use on each.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "rayonet/version.hpp"
#include "runtime/device.hpp"
#include "runtime/device_profile.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

static nlohmann::json profile_json(const DeviceProfile& p) {
  nlohmann::json parameters = nlohmann::json::object();
  for (const auto& [name, value] : p.parameters()) parameters[name] = value;
  const std::string tuned = "tuning file ";
  const nlohmann::json tuning_file =
      p.origin.rfind(tuned, 0) == 0 ? nlohmann::json(p.origin.substr(tuned.size())) : nlohmann::json(nullptr);
  return {{"class", p.device_class}, {"origin", p.origin}, {"tuning_file", tuning_file}, {"parameters", parameters}};
}

static nlohmann::json device_json(const DeviceInfo& d) {
  return {{"index", d.index},
          {"platform", d.platform_name},
          {"platform_version", d.platform_version},
          {"name", d.name},
          {"vendor", d.vendor},
          {"type", d.type_name()},
          {"driver_version", d.driver_version},
          {"opencl_c_version", d.opencl_c_version},
          {"compute_units", d.compute_units},
          {"global_mem_bytes", d.global_mem_bytes},
          {"max_alloc_bytes", d.max_alloc_bytes},
          {"local_mem_bytes", d.local_mem_bytes},
          {"max_work_group_size", d.max_work_group_size},
          {"profile", profile_json(choose_profile(d))}};
}

void add_devices_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd = app.add_subcommand("devices", "List OpenCL platforms and devices");
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "Print JSON instead of a table");
  cmd->callback([&global, json] {
    const auto devices = list_devices();
    const DeviceInfo selected = select_device(global.device);  // throws, listing devices, on a bad selector
    if (*json) {
      nlohmann::json out = {{"rayonet_version", RAYONET_VERSION}, {"selected", selected.index}};
      out["devices"] = nlohmann::json::array();
      for (const auto& d : devices) out["devices"].push_back(device_json(d));
      std::cout << out.dump(2) << "\n";
      return;
    }
    std::string platform;
    for (const auto& d : devices) {
      if (d.platform_name != platform) {
        platform = d.platform_name;
        std::printf("platform: %s (%s)\n", d.platform_name.c_str(), d.platform_version.c_str());
      }
      std::printf("%s [%d] %s\n", d.index == selected.index ? "*" : " ", d.index, d.name.c_str());
      std::printf("      type %s, %u compute units, %.1f GiB memory (max buffer %.1f GiB), %.0f KiB local\n",
                  d.type_name().c_str(), d.compute_units, d.global_mem_bytes / 1073741824.0,
                  d.max_alloc_bytes / 1073741824.0, d.local_mem_bytes / 1024.0);
      std::printf("      max work-group %zu, %s, driver %s\n", d.max_work_group_size, d.opencl_c_version.c_str(),
                  d.driver_version.c_str());
      const DeviceProfile profile = choose_profile(d);
      std::printf("      profile %s (%s)\n", profile.device_class.c_str(), profile.origin.c_str());
    }
    std::printf("* = selected (choose with --device or RAYONET_DEVICE: an index, cpu, gpu, or part of a name)\n");
  });
}

}  // namespace rayonet::tools

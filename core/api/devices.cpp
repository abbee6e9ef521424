// rayonet::devices() of include/rayonet/rayonet.hpp over runtime/device.
#include "rayonet/rayonet.hpp"
#include "runtime/device.hpp"

namespace rayonet {

std::vector<Device> devices() {
  const std::vector<DeviceInfo> found = list_devices();
  const int selected = select_device().index;
  std::vector<Device> out;
  for (const DeviceInfo& d : found) {
    Device device;
    device.index = d.index;
    device.name = d.name;
    device.platform = d.platform_name;
    device.vendor = d.vendor;
    device.type = d.type_name();
    device.driver_version = d.driver_version;
    device.opencl_c_version = d.opencl_c_version;
    device.compute_units = d.compute_units;
    device.global_mem_bytes = d.global_mem_bytes;
    device.selected = d.index == selected;
    out.push_back(device);
  }
  return out;
}

}  // namespace rayonet

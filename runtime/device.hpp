// Enumeration of OpenCL platforms and devices, and choosing one by a selector string.
#pragma once

#include <CL/cl.h>

#include <cstdint>
#include <string>
#include <vector>

namespace rayonet {

struct DeviceInfo {
  int index = 0;  // position in list_devices(), the number a selector uses
  cl_platform_id platform = nullptr;
  cl_device_id id = nullptr;
  std::string platform_name;
  std::string platform_version;
  std::string name;
  std::string vendor;
  std::string driver_version;
  std::string opencl_c_version;  // as reported, e.g. "OpenCL C 1.2 PoCL"
  int opencl_c_major = 1;
  int opencl_c_minor = 0;
  bool is_gpu = false;
  bool is_cpu = false;
  std::uint32_t compute_units = 0;
  std::uint64_t global_mem_bytes = 0;
  std::uint64_t max_alloc_bytes = 0;
  std::uint64_t local_mem_bytes = 0;
  std::size_t max_work_group_size = 0;
  std::uint32_t mem_base_addr_align_bits = 0;
  // Floats per native vector register (PoCL on a CPU: 16 with AVX-512, 8 with AVX2); 0 unknown.
  std::uint32_t native_float_vector_width = 0;

  std::string type_name() const;  // "gpu", "cpu" or "other"
};

// Every device of every platform, in platform order. Throws Error with an installation hint
// when no OpenCL platform exists.
std::vector<DeviceInfo> list_devices();

// Chooses a device. selector is an index into list_devices(), "cpu", "gpu", or a
// case-insensitive substring of the device or platform name. An empty selector falls back to
// the RAYONET_DEVICE environment variable, and then to the first GPU, else the first CPU.
// A selector that matches nothing throws Error listing the devices that exist.
DeviceInfo select_device(const std::string& selector = "");

// Before the first OpenCL call, PoCL's settings where the user set none: POCL_CACHE_DIR at
// rayonet's own cache (PoCL fails to enumerate devices when its cache folder is not
// writable), and POCL_WORK_GROUP_SPECIALIZATION=0 (no second compile of each kernel at its
// first launch).
void prepare_opencl_environment();

// rayonet's cache folder: $RAYONET_CACHE_DIR, else $XDG_CACHE_HOME/rayonet, else
// ~/.cache/rayonet, else a folder under the system temp dir.
std::string cache_dir();

}  // namespace rayonet

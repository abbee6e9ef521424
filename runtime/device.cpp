#include "runtime/device.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "runtime/cl_error.hpp"

namespace rayonet {

namespace fs = std::filesystem;

std::string DeviceInfo::type_name() const { return is_gpu ? "gpu" : is_cpu ? "cpu" : "other"; }

static const char* env_or_null(const char* name) {
  const char* v = std::getenv(name);
  return (v && *v) ? v : nullptr;
}

std::string cache_dir() {
  if (const char* d = env_or_null("RAYONET_CACHE_DIR")) return d;
  if (const char* d = env_or_null("XDG_CACHE_HOME")) return (fs::path(d) / "rayonet").string();
  if (const char* d = env_or_null("HOME")) return (fs::path(d) / ".cache" / "rayonet").string();
  return (fs::temp_directory_path() / "rayonet-cache").string();
}

void prepare_opencl_environment() {
  // PoCL compiles every kernel a second time at its first launch with each work-group size,
  // unless told to run the generic work-group function that clBuildProgram already compiled:
  // those compiles were most of a first run (docs/BENCHMARKS.md#first-run), and the kernels
  // give each work-item explicit vectors, so they run as fast without. PoCL reads the variable
  // once, at its first launch; a value the user set is kept.
  setenv("POCL_WORK_GROUP_SPECIALIZATION", "0", 0);
  if (env_or_null("POCL_CACHE_DIR")) return;
  std::error_code ec;
  fs::path dir = fs::path(cache_dir()) / "pocl";
  fs::create_directories(dir, ec);
  if (ec) {
    dir = fs::temp_directory_path() / "rayonet-pocl-cache";
    fs::create_directories(dir, ec);
  }
  if (!ec) setenv("POCL_CACHE_DIR", dir.c_str(), 0);
}

// A string property of a platform or a device (get: clGetPlatformInfo or clGetDeviceInfo,
// named `getter` in errors), without the terminating NUL.
template <class Get, class Object, class Info>
static std::string info_string(Get get, const char* getter, Object object, Info what) {
  size_t size = 0;
  cl_check(get(object, what, 0, nullptr, &size), getter);
  std::string s(size, '\0');
  cl_check(get(object, what, size, s.data(), nullptr), getter);
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

static std::string platform_string(cl_platform_id p, cl_platform_info what) {
  return info_string(clGetPlatformInfo, "clGetPlatformInfo", p, what);
}

static std::string device_string(cl_device_id d, cl_device_info what) {
  return info_string(clGetDeviceInfo, "clGetDeviceInfo", d, what);
}

template <class T>
static T device_value(cl_device_id d, cl_device_info what) {
  T v{};
  RAYONET_CL_CHECK(clGetDeviceInfo(d, what, sizeof(T), &v, nullptr));
  return v;
}

// "OpenCL C 1.2 PoCL" -> (1, 2)
static void parse_c_version(const std::string& s, int& major, int& minor) {
  const std::string prefix = "OpenCL C ";
  major = 1;
  minor = 0;
  if (s.compare(0, prefix.size(), prefix) != 0) return;
  std::istringstream in(s.substr(prefix.size()));
  char dot = 0;
  in >> major >> dot >> minor;
}

std::vector<DeviceInfo> list_devices() {
  prepare_opencl_environment();
  cl_uint num_platforms = 0;
  cl_int err = clGetPlatformIDs(0, nullptr, &num_platforms);
  if (err == -1001 /* CL_PLATFORM_NOT_FOUND_KHR */ || (err == CL_SUCCESS && num_platforms == 0))
    throw Error(
        "no OpenCL platform found: install an OpenCL driver, e.g. 'apt-get install pocl-opencl-icd' "
        "for the CPU (scripts/setup.sh does this)");
  RAYONET_CL_CHECK(err);
  std::vector<cl_platform_id> platforms(num_platforms);
  RAYONET_CL_CHECK(clGetPlatformIDs(num_platforms, platforms.data(), nullptr));

  std::vector<DeviceInfo> out;
  for (cl_platform_id p : platforms) {
    cl_uint n = 0;
    err = clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, 0, nullptr, &n);
    if (err == CL_DEVICE_NOT_FOUND || n == 0) continue;
    RAYONET_CL_CHECK(err);
    std::vector<cl_device_id> ids(n);
    RAYONET_CL_CHECK(clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, n, ids.data(), nullptr));
    const std::string pname = platform_string(p, CL_PLATFORM_NAME);
    const std::string pversion = platform_string(p, CL_PLATFORM_VERSION);
    for (cl_device_id d : ids) {
      DeviceInfo info;
      info.index = static_cast<int>(out.size());
      info.platform = p;
      info.id = d;
      info.platform_name = pname;
      info.platform_version = pversion;
      info.name = device_string(d, CL_DEVICE_NAME);
      info.vendor = device_string(d, CL_DEVICE_VENDOR);
      info.driver_version = device_string(d, CL_DRIVER_VERSION);
      info.opencl_c_version = device_string(d, CL_DEVICE_OPENCL_C_VERSION);
      parse_c_version(info.opencl_c_version, info.opencl_c_major, info.opencl_c_minor);
      const auto type = device_value<cl_device_type>(d, CL_DEVICE_TYPE);
      info.is_gpu = (type & CL_DEVICE_TYPE_GPU) != 0;
      info.is_cpu = (type & CL_DEVICE_TYPE_CPU) != 0;
      info.compute_units = device_value<cl_uint>(d, CL_DEVICE_MAX_COMPUTE_UNITS);
      info.global_mem_bytes = device_value<cl_ulong>(d, CL_DEVICE_GLOBAL_MEM_SIZE);
      info.max_alloc_bytes = device_value<cl_ulong>(d, CL_DEVICE_MAX_MEM_ALLOC_SIZE);
      info.local_mem_bytes = device_value<cl_ulong>(d, CL_DEVICE_LOCAL_MEM_SIZE);
      info.max_work_group_size = device_value<size_t>(d, CL_DEVICE_MAX_WORK_GROUP_SIZE);
      info.mem_base_addr_align_bits = device_value<cl_uint>(d, CL_DEVICE_MEM_BASE_ADDR_ALIGN);
      info.native_float_vector_width = device_value<cl_uint>(d, CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT);
      out.push_back(std::move(info));
    }
  }
  if (out.empty()) throw Error("OpenCL platforms exist but none has a device");
  return out;
}

static std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

static bool is_index(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

DeviceInfo select_device(const std::string& selector_arg) {
  std::string selector = selector_arg;
  std::string source = "--device";
  if (selector.empty()) {
    if (const char* env = env_or_null("RAYONET_DEVICE")) {
      selector = env;
      source = "RAYONET_DEVICE";
    }
  }
  const std::vector<DeviceInfo> devices = list_devices();
  if (selector.empty()) {
    for (const auto& d : devices)
      if (d.is_gpu) return d;
    for (const auto& d : devices)
      if (d.is_cpu) return d;
    return devices.front();
  }

  const std::string want = lower(selector);
  if (is_index(want)) {
    const unsigned long i = std::stoul(want);
    if (i < devices.size()) return devices[i];
  } else if (want == "gpu" || want == "cpu") {
    for (const auto& d : devices)
      if (d.type_name() == want) return d;
  } else {
    for (const auto& d : devices)
      if (lower(d.name).find(want) != std::string::npos) return d;
    for (const auto& d : devices)
      if (lower(d.platform_name).find(want) != std::string::npos) return d;
  }

  std::ostringstream msg;
  msg << "no OpenCL device matches " << source << " '" << selector << "'; devices that exist:";
  for (const auto& d : devices)
    msg << "\n  [" << d.index << "] " << d.name << " (" << d.type_name() << ", " << d.platform_name << ")";
  msg << "\nselect one by index, by 'cpu' or 'gpu', or by part of its name";
  throw Error(msg.str());
}

}  // namespace rayonet

#include "runtime/context.hpp"

#include <cstdio>
#include <filesystem>

namespace rayonet {

static std::string program_cache_dir(const ContextOptions& options) {
  if (options.program_cache_dir == "off") return "";
  if (!options.program_cache_dir.empty()) return options.program_cache_dir;
  return (std::filesystem::path(cache_dir()) / "programs").string();
}

Context::Context(const std::string& selector, const ContextOptions& options)
    : Context(select_device(selector), options) {}

Context::Context(const DeviceInfo& device, const ContextOptions& options)
    : device_(device), profile_(choose_profile(device)) {
  cl_int err = CL_SUCCESS;
  const cl_context_properties props[] = {CL_CONTEXT_PLATFORM,
                                         reinterpret_cast<cl_context_properties>(device_.platform), 0};
  context_ = clCreateContext(props, 1, &device_.id, nullptr, nullptr, &err);
  RAYONET_CL_CHECK(err);
  // clCreateCommandQueue is deprecated in 2.0 but is the one call every 1.2 driver has.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
  queue_ = clCreateCommandQueue(context_, device_.id, CL_QUEUE_PROFILING_ENABLE, &err);
#pragma GCC diagnostic pop
  if (err != CL_SUCCESS) {
    clReleaseContext(context_);
    RAYONET_CL_CHECK(err);
  }
  allocator_ = std::make_unique<Allocator>(context_, device_.name, device_.max_alloc_bytes, device_.global_mem_bytes);
  programs_ = std::make_unique<ProgramCache>(context_, device_, program_cache_dir(options));
  profiler_ = std::make_unique<Profiler>(options.profile);
}

void Context::set_profile(const DeviceProfile& profile) {
  profile.check(device_, "device profile on " + device_.name);
  profile_ = profile;
}

Context::~Context() {
  clFinish(queue_);
  if (profiler_->enabled()) {
    try {
      profiler_->collect();
      std::fprintf(stderr, "rayonet profile (%s):\n%s", device_.name.c_str(), profiler_->table().c_str());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "rayonet profile unavailable: %s\n", e.what());
    }
  }
  profiler_.reset();
  programs_.reset();
  allocator_.reset();
  clReleaseCommandQueue(queue_);
  clReleaseContext(context_);
}

void Context::finish() {
  RAYONET_CL_CHECK(clFinish(queue_));
  if (profiler_->enabled()) profiler_->collect();
}

void Context::record(const char* name, cl_event ev) {
  if (!ev) return;
  profiler_->record(name, ev);
}

void Context::enqueue(cl_kernel kernel, std::vector<std::size_t> global, const std::vector<std::size_t>& local) {
  if (!local.empty() && local.size() != global.size())
    throw Error("Context::launch: global and local ranges have different dimensions");
  for (std::size_t d = 0; d < local.size(); ++d) {
    if (local[d] == 0) throw Error("Context::launch: local size 0");
    global[d] = (global[d] + local[d] - 1) / local[d] * local[d];
  }
  for (std::size_t g : global)
    if (g == 0) return;  // nothing to do
  cl_event ev = nullptr;
  const cl_int err = clEnqueueNDRangeKernel(queue_, kernel, static_cast<cl_uint>(global.size()), nullptr,
                                            global.data(), local.empty() ? nullptr : local.data(), 0, nullptr,
                                            event_slot(&ev));
  if (err != CL_SUCCESS) {
    char name[128] = {0};
    clGetKernelInfo(kernel, CL_KERNEL_FUNCTION_NAME, sizeof name - 1, name, nullptr);
    throw ClError(err, "clEnqueueNDRangeKernel", name);
  }
  if (ev) {
    char name[128] = {0};
    clGetKernelInfo(kernel, CL_KERNEL_FUNCTION_NAME, sizeof name - 1, name, nullptr);
    record(name, ev);
    if (profiler_->pending() >= 4096) finish();  // bound the number of live events
  }
}

}  // namespace rayonet

// A device context: the chosen device, its profile (the kernel parameters ops use on it), its
// OpenCL context, one in-order profiling queue, the caching allocator, the program cache and
// the profiler. Everything that touches the device
// goes through a Context. Launches are not thread-safe: one thread drives a context.
#pragma once

#include <CL/cl.h>

#include <cstddef>
#include <initializer_list>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "runtime/allocator.hpp"
#include "runtime/buffer.hpp"
#include "runtime/device.hpp"
#include "runtime/cl_error.hpp"
#include "runtime/device_profile.hpp"
#include "runtime/profiler.hpp"
#include "runtime/program_cache.hpp"

namespace rayonet {

// A __local kernel argument of the given size.
struct LocalMemory {
  std::size_t bytes;
};

struct ContextOptions {
  // Where program binaries are cached on disk; empty means <cache_dir()>/programs,
  // and "off" disables the disk cache.
  std::string program_cache_dir;
  bool profile = profiling_requested();
};

class Context {
 public:
  // Selects a device with select_device(selector); the profile is choose_profile(device).
  explicit Context(const std::string& selector = "", const ContextOptions& options = {});
  Context(const DeviceInfo& device, const ContextOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  const DeviceInfo& device() const { return device_; }
  const DeviceProfile& profile() const { return profile_; }
  // Replaces the profile (the tuner times candidates this way); throws Error, keeping the
  // current one, when `profile` cannot run on the device. Later launches use the new values.
  void set_profile(const DeviceProfile& profile);
  cl_context handle() const { return context_; }
  cl_command_queue queue() const { return queue_; }
  Allocator& allocator() { return *allocator_; }
  ProgramCache& programs() { return *programs_; }
  Profiler& profiler() { return *profiler_; }

  template <class T>
  Buffer<T> alloc(std::size_t count) {
    return Buffer<T>(allocator_->allocate(count * sizeof(T)), 0, count);
  }

  // Blocking copies between host memory and a buffer view (all of its elements).
  template <class T>
  void write(const Buffer<T>& dst, const T* src) {
    if (dst.empty()) return;
    cl_event ev = nullptr;
    RAYONET_CL_CHECK(clEnqueueWriteBuffer(queue_, dst.mem(), CL_TRUE, dst.offset() * sizeof(T), dst.bytes(), src, 0,
                                          nullptr, event_slot(&ev)));
    record("[write]", ev);
  }
  template <class T>
  void read(const Buffer<T>& src, T* dst) {
    if (src.empty()) return;
    cl_event ev = nullptr;
    RAYONET_CL_CHECK(clEnqueueReadBuffer(queue_, src.mem(), CL_TRUE, src.offset() * sizeof(T), src.bytes(), dst, 0,
                                         nullptr, event_slot(&ev)));
    record("[read]", ev);
  }
  template <class T>
  Buffer<T> upload(const std::vector<T>& host) {
    Buffer<T> b = alloc<T>(host.size());
    write(b, host.data());
    return b;
  }
  template <class T>
  std::vector<T> download(const Buffer<T>& src) {
    std::vector<T> host(src.size());
    read(src, host.data());
    return host;
  }
  // Sets every element of the view to value (asynchronous).
  template <class T>
  void fill(const Buffer<T>& dst, T value) {
    if (dst.empty()) return;
    cl_event ev = nullptr;
    RAYONET_CL_CHECK(clEnqueueFillBuffer(queue_, dst.mem(), &value, sizeof(T), dst.offset() * sizeof(T), dst.bytes(),
                                         0, nullptr, event_slot(&ev)));
    record("[fill]", ev);
  }
  // Device-side copy of src into dst (same element count; asynchronous).
  template <class T>
  void copy(const Buffer<T>& src, const Buffer<T>& dst) {
    if (src.size() != dst.size())
      throw Error("Context::copy: sizes differ (" + std::to_string(src.size()) + " vs " + std::to_string(dst.size()) +
                  ")");
    if (src.empty()) return;
    cl_event ev = nullptr;
    RAYONET_CL_CHECK(clEnqueueCopyBuffer(queue_, src.mem(), dst.mem(), src.offset() * sizeof(T),
                                         dst.offset() * sizeof(T), src.bytes(), 0, nullptr, event_slot(&ev)));
    record("[copy]", ev);
  }

  // A kernel from kernels/<source_name>, built with the given -D options (cached).
  cl_kernel kernel(const std::string& source_name, const std::string& kernel_name, const std::string& options = "") {
    return programs_->kernel(source_name, kernel_name, options);
  }

  // Sets the arguments and enqueues kernel over `global` work-items in groups of `local`
  // (empty: the driver chooses). Each global size is rounded up to a multiple of its local
  // size, so kernels check their bounds.
  template <class... Args>
  void launch(cl_kernel kernel, std::initializer_list<std::size_t> global, std::initializer_list<std::size_t> local,
              const Args&... args) {
    cl_uint index = 0;
    (set_arg(kernel, index++, args), ...);
    enqueue(kernel, std::vector<std::size_t>(global), std::vector<std::size_t>(local));
  }

  void finish();

 private:
  template <class T>
  static void set_arg(cl_kernel k, cl_uint i, const Buffer<T>& b) {
    cl_mem m = b.mem();
    RAYONET_CL_CHECK(clSetKernelArg(k, i, sizeof(cl_mem), &m));
  }
  static void set_arg(cl_kernel k, cl_uint i, const LocalMemory& l) {
    RAYONET_CL_CHECK(clSetKernelArg(k, i, l.bytes, nullptr));
  }
  template <class T, class = std::enable_if_t<std::is_arithmetic_v<T>>>
  static void set_arg(cl_kernel k, cl_uint i, const T& v) {
    RAYONET_CL_CHECK(clSetKernelArg(k, i, sizeof(T), &v));
  }

  void enqueue(cl_kernel kernel, std::vector<std::size_t> global, const std::vector<std::size_t>& local);
  cl_event* event_slot(cl_event* ev) { return profiler_->enabled() ? ev : nullptr; }
  void record(const char* name, cl_event ev);

  DeviceInfo device_;
  DeviceProfile profile_;
  cl_context context_ = nullptr;
  cl_command_queue queue_ = nullptr;
  std::unique_ptr<Allocator> allocator_;
  std::unique_ptr<ProgramCache> programs_;
  std::unique_ptr<Profiler> profiler_;
};

}  // namespace rayonet

#include "runtime/program_cache.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include "rayonet/version.hpp"
#include "runtime/build_worker.hpp"
#include "runtime/cl_error.hpp"
#include "runtime/hash.hpp"
#include "runtime/kernel_sources.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'R', 'A', 'Y', 'O', 'C', 'L', 'B', '1'};

// Disk entry layout: magic[8], payload size (u64), FNV-1a of payload (u64), payload.
struct EntryHeader {
  char magic[8];
  std::uint64_t size;
  std::uint64_t checksum;
};

std::string build_log(cl_program program, cl_device_id device) {
  size_t size = 0;
  if (clGetProgramBuildInfo(program, device, CL_PROGRAM_BUILD_LOG, 0, nullptr, &size) != CL_SUCCESS) return "";
  std::string log(size, '\0');
  clGetProgramBuildInfo(program, device, CL_PROGRAM_BUILD_LOG, size, log.data(), nullptr);
  while (!log.empty() && (log.back() == '\0' || log.back() == '\n')) log.pop_back();
  return log;
}

// The program's binary for its one device ("" when the driver gives none). On PoCL this
// compiles every kernel of the program.
std::string program_binary(cl_program program) {
  size_t size = 0;
  if (clGetProgramInfo(program, CL_PROGRAM_BINARY_SIZES, sizeof size, &size, nullptr) != CL_SUCCESS || size == 0)
    return "";
  std::string binary(size, '\0');
  unsigned char* ptr = reinterpret_cast<unsigned char*>(binary.data());
  if (clGetProgramInfo(program, CL_PROGRAM_BINARIES, sizeof ptr, &ptr, nullptr) != CL_SUCCESS) return "";
  return binary;
}

std::string choose_base_options(const DeviceInfo& d) {
  std::string std_flag = "-cl-std=CL1.2";
  if (d.opencl_c_major >= 3)
    std_flag = "-cl-std=CL3.0";
  else if (d.opencl_c_major == 2)
    std_flag = "-cl-std=CL2.0";
  else if (d.opencl_c_minor < 2)
    std_flag = "-cl-std=CL1.1";
  const int version = d.opencl_c_major * 100 + d.opencl_c_minor * 10;
  std::string options = std_flag + " -DRAYONET_OPENCL_C_VERSION=" + std::to_string(version);
#ifndef NDEBUG
  // Debug launches check their arguments against the kernels' declarations (kernel_arg_check.hpp).
  options += " -cl-kernel-arg-info";
#endif
  return options;
}

}  // namespace

ProgramCache::ProgramCache(cl_context context, const DeviceInfo& device, std::string disk_dir)
    : context_(context), device_(device), disk_dir_(std::move(disk_dir)), base_options_(choose_base_options(device)) {
  RAYONET_CL_CHECK(clRetainContext(context_));
}

ProgramCache::~ProgramCache() {
  for (auto& [key, k] : kernels_) clReleaseKernel(k);
  for (auto& [key, p] : programs_) clReleaseProgram(p);
  clReleaseContext(context_);
}

std::string ProgramCache::disk_entry_path(const std::string& source, const std::string& options) const {
  if (disk_dir_.empty()) return "";
  std::uint64_t h = fnv1a64(device_.name);
  h = fnv1a64("|" + device_.driver_version + "|" + device_.platform_version + "|", h);
  h = fnv1a64(RAYONET_VERSION, h);
  h = fnv1a64("|" + hex64(fnv1a64(source)) + "|" + base_options_ + " " + options, h);
  return (fs::path(disk_dir_) / ("program-" + hex64(h) + ".bin")).string();
}

cl_program ProgramCache::build_from_source(cl_context context, const std::string& label, const std::string& source,
                                           const std::string& options) {
  const char* text = source.c_str();
  const size_t length = source.size();
  cl_int err = CL_SUCCESS;
  cl_program program = clCreateProgramWithSource(context, 1, &text, &length, &err);
  RAYONET_CL_CHECK(err);
  const std::string all_options = base_options_ + " " + options;
  err = clBuildProgram(program, 1, &device_.id, all_options.c_str(), nullptr, nullptr);
  if (err != CL_SUCCESS) {
    const std::string log = build_log(program, device_.id);
    clReleaseProgram(program);
    if (err == CL_BUILD_PROGRAM_FAILURE || err == CL_INVALID_BUILD_OPTIONS) throw BuildError(label, all_options, log);
    throw ClError(err, "clBuildProgram", label);
  }
  return program;
}

cl_program ProgramCache::load_from_disk(const std::string& path, const std::string& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return nullptr;
  EntryHeader header{};
  if (!in.read(reinterpret_cast<char*>(&header), sizeof header)) return nullptr;
  if (std::memcmp(header.magic, kMagic, sizeof kMagic) != 0 || header.size == 0 || header.size > (1ull << 30))
    return nullptr;
  std::string payload(header.size, '\0');
  if (!in.read(payload.data(), static_cast<std::streamsize>(header.size))) return nullptr;
  if (fnv1a64(payload) != header.checksum) return nullptr;
  return load_binary(payload, options);
}

cl_program ProgramCache::load_binary(const std::string& binary, const std::string& options) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(binary.data());
  const size_t size = binary.size();
  cl_int binary_status = CL_SUCCESS, err = CL_SUCCESS;
  cl_program program = clCreateProgramWithBinary(context_, 1, &device_.id, &size, &bytes, &binary_status, &err);
  if (err != CL_SUCCESS || binary_status != CL_SUCCESS) {
    if (program) clReleaseProgram(program);
    return nullptr;
  }
  const std::string all_options = base_options_ + " " + options;
  if (clBuildProgram(program, 1, &device_.id, all_options.c_str(), nullptr, nullptr) != CL_SUCCESS) {
    clReleaseProgram(program);
    return nullptr;
  }
  return program;
}

void ProgramCache::store_to_disk(const std::string& path, const std::string& payload) {
  if (path.empty() || payload.empty()) return;
  // The disk cache is an optimisation: any failure here leaves the cache without the entry.
  std::error_code ec;
  fs::create_directories(disk_dir_, ec);
  static std::atomic<unsigned> counter{0};
  const std::string tmp = path + ".tmp." + std::to_string(getpid()) + "." + std::to_string(counter++);
  EntryHeader header{};
  std::memcpy(header.magic, kMagic, sizeof kMagic);
  header.size = payload.size();
  header.checksum = fnv1a64(payload);
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return;
  bool ok = std::fwrite(&header, sizeof header, 1, f) == 1 &&
            std::fwrite(payload.data(), 1, payload.size(), f) == payload.size();
  ok = (std::fflush(f) == 0) && ok;
  ok = (fsync(fileno(f)) == 0) && ok;
  ok = (std::fclose(f) == 0) && ok;
  if (ok) fs::rename(tmp, path, ec);
  if (!ok || ec) fs::remove(tmp, ec);
}

void ProgramCache::announce_build(const std::string& label, const std::string& options, double seconds) {
  // A compile takes seconds on a CPU device: say what is happening, once per cache, then one
  // line per program. A warm disk cache compiles nothing and prints nothing. Called with
  // mutex_ held.
  if (stats_.builds == 0)
    std::fprintf(stderr, "rayonet: compiling OpenCL kernels for %s (%s)\n", device_.name.c_str(),
                 disk_dir_.empty() ? "the disk cache is off" : ("one time: cached in " + disk_dir_).c_str());
  stats_.builds++;
  std::fprintf(stderr, "rayonet:   program %zu: %s%s compiled in %.1f s\n", stats_.builds, label.c_str(),
               options.empty() ? "" : (" " + options).c_str(), seconds);
}

cl_program ProgramCache::program(const std::string& label, const std::string& source, const std::string& options) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto key = std::make_pair(hex64(fnv1a64(source)), options);
  if (auto it = programs_.find(key); it != programs_.end()) {
    stats_.memory_hits++;
    return it->second;
  }
  const std::string path = disk_entry_path(source, options);
  cl_program program = nullptr;
  if (!path.empty() && fs::exists(path)) {
    program = load_from_disk(path, options);
    if (program)
      stats_.disk_hits++;
    else
      stats_.disk_rejects++;
  }
  if (!program) {
    const auto t0 = std::chrono::steady_clock::now();
    program = build_from_source(context_, label, source, options);
    announce_build(label, options, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (!path.empty()) store_to_disk(path, program_binary(program));
  }
  programs_.emplace(key, program);
  return program;
}

struct ProgramCache::Build {
  std::string label, source, options, path;
  std::string binary;    // filled by a worker thread
  bool on_disk = false;  // compiled into the disk cache by a worker process
  std::exception_ptr error;
};

void ProgramCache::compile_in_workers(std::vector<Build>& builds) {
  std::atomic<std::size_t> next{0};
  // In this process: one OpenCL context per thread, the binary handed back in memory.
  const auto compile_here = [&](cl_context context, cl_int context_error, Build& b) {
    try {
      RAYONET_CL_CHECK(context_error);
      const auto t0 = std::chrono::steady_clock::now();
      cl_program program = build_from_source(context, b.label, b.source, b.options);
      // The binary holds every kernel of the program compiled, the larger part of the work.
      b.binary = program_binary(program);
      clReleaseProgram(program);
      store_to_disk(b.path, b.binary);
      std::lock_guard<std::mutex> lock(mutex_);
      announce_build(b.label, b.options, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    } catch (...) {
      b.error = std::current_exception();
    }
  };
  const auto work = [&](bool use_process) {
    // A worker process where one can start; a build it fails on is compiled here instead.
    std::unique_ptr<BuildWorker> process;
    if (use_process) process = std::make_unique<BuildWorker>(device_, disk_dir_);
    cl_context context = nullptr;
    cl_int context_error = CL_SUCCESS;
    for (std::size_t i = next++; i < builds.size(); i = next++) {
      Build& b = builds[i];
      const auto t0 = std::chrono::steady_clock::now();
      if (process && process->compile({b.label, b.options})) {
        b.on_disk = true;
        std::lock_guard<std::mutex> lock(mutex_);
        stats_.worker_builds++;
        announce_build(b.label, b.options, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        continue;
      }
      if (!context) {
        const cl_context_properties props[] = {CL_CONTEXT_PLATFORM,
                                               reinterpret_cast<cl_context_properties>(device_.platform), 0};
        context = clCreateContext(props, 1, &device_.id, nullptr, nullptr, &context_error);
      }
      compile_here(context, context_error, b);
    }
    if (context) clReleaseContext(context);
  };
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t helpers = std::min<std::size_t>(cores, builds.size()) - (builds.empty() ? 0 : 1);
  const bool processes = !build_worker_command().empty() && !disk_dir_.empty();
  std::vector<std::thread> workers;
  for (std::size_t t = 0; t < helpers; ++t) workers.emplace_back(work, processes);
  work(false);
  for (std::thread& w : workers) w.join();
}

void ProgramCache::prebuild(const std::vector<ProgramRequest>& requests) {
  std::vector<Build> builds;
  std::set<std::pair<std::string, std::string>> queued;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const ProgramRequest& r : requests) {
      std::string source = kernel_source(r.source_name);
      const auto key = std::make_pair(hex64(fnv1a64(source)), r.options);
      if (programs_.count(key) || !queued.insert(key).second) continue;
      const std::string path = disk_entry_path(source, r.options);
      if (!path.empty() && fs::exists(path)) {
        if (cl_program program = load_from_disk(path, r.options)) {
          stats_.disk_hits++;
          programs_.emplace(key, program);
          continue;
        }
        stats_.disk_rejects++;
      }
      builds.push_back({r.source_name, std::move(source), r.options, path, "", false, nullptr});
    }
  }
  compile_in_workers(builds);
  for (const Build& b : builds)
    if (b.error) std::rethrow_exception(b.error);
  std::lock_guard<std::mutex> lock(mutex_);
  for (const Build& b : builds) {
    // A driver that gives no binary, or one this context does not take, compiles here again.
    cl_program program = b.binary.empty() ? nullptr : load_binary(b.binary, b.options);
    if (!program && b.on_disk) program = load_from_disk(b.path, b.options);
    if (!program) program = build_from_source(context_, b.label, b.source, b.options);
    programs_.emplace(std::make_pair(hex64(fnv1a64(b.source)), b.options), program);
  }
}

cl_kernel ProgramCache::kernel_from_source(const std::string& label, const std::string& source,
                                           const std::string& kernel_name, const std::string& options) {
  cl_program prog = program(label, source, options);
  std::lock_guard<std::mutex> lock(mutex_);
  const auto key = std::make_pair(prog, kernel_name);
  if (auto it = kernels_.find(key); it != kernels_.end()) return it->second;
  cl_int err = CL_SUCCESS;
  cl_kernel k = clCreateKernel(prog, kernel_name.c_str(), &err);
  if (err != CL_SUCCESS) throw ClError(err, "clCreateKernel", kernel_name + " in " + label);
  kernels_.emplace(key, k);
  return k;
}

cl_kernel ProgramCache::kernel(const std::string& source_name, const std::string& kernel_name,
                               const std::string& options) {
  // Fast path for launches: no source loading or hashing once a kernel exists.
  const auto key = std::make_tuple(source_name, kernel_name, options);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (auto it = named_kernels_.find(key); it != named_kernels_.end()) return it->second;
  }
  cl_kernel k = kernel_from_source(source_name, kernel_source(source_name), kernel_name, options);
  std::lock_guard<std::mutex> lock(mutex_);
  named_kernels_.emplace(key, k);
  return k;
}

ProgramCacheStats ProgramCache::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace rayonet

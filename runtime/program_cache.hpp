// Builds OpenCL programs once. An in-memory cache is keyed by source hash and options (one
// cache per device context); an on-disk cache of program binaries is keyed by device name,
// driver version, rayonet version, source hash and options. Disk entries carry a checksum,
// are written atomically, and an entry that fails to verify or load is rebuilt from source.
// Compiling from source is announced on stderr (the device and the cache folder, then a line
// per program), since a cold cache takes seconds to minutes on a CPU device; cache hits are
// silent. prebuild() compiles the programs a command is known to need up front, on several
// threads or worker processes.
#pragma once

#include <CL/cl.h>

#include <cstddef>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "runtime/device.hpp"

namespace rayonet {

// One program of an embedded kernel file (kernel_sources.hpp): the file and its options.
struct ProgramRequest {
  std::string source_name;
  std::string options;
};

struct ProgramCacheStats {
  std::size_t memory_hits = 0;
  std::size_t disk_hits = 0;
  std::size_t builds = 0;        // compilations from source
  std::size_t worker_builds = 0;  // of them, in worker processes (build_worker.hpp)
  std::size_t disk_rejects = 0;  // disk entries that were corrupt or failed to load
};

class ProgramCache {
 public:
  // disk_dir empty disables the disk cache.
  ProgramCache(cl_context context, const DeviceInfo& device, std::string disk_dir);
  ~ProgramCache();
  ProgramCache(const ProgramCache&) = delete;
  ProgramCache& operator=(const ProgramCache&) = delete;

  // The built program for `source` with `options` appended to the device's base options.
  // `label` names the program in errors and the build log. Throws BuildError with the
  // compiler's log when compilation fails.
  cl_program program(const std::string& label, const std::string& source, const std::string& options);

  // A kernel of the embedded source file `source_name` (see kernel_sources.hpp).
  cl_kernel kernel(const std::string& source_name, const std::string& kernel_name, const std::string& options = "");

  // Builds, or loads from disk, every program of `requests` that is not in memory yet, up to
  // one per core at a time: this thread compiles in an OpenCL context of its own, and each
  // other core's share goes to a worker process (build_worker.hpp) when a worker command is
  // set and the disk cache is on, else to a thread, whose compiles overlap only where the
  // driver compiles in parallel (PoCL runs one at a time per process: its LLVM layer is
  // behind one lock). The binaries are then loaded into this cache's context. Throws
  // BuildError as program() does.
  void prebuild(const std::vector<ProgramRequest>& requests);

  // A kernel from source text given directly (tests, generated code).
  cl_kernel kernel_from_source(const std::string& label, const std::string& source,
                               const std::string& kernel_name, const std::string& options = "");

  // Options every program gets: -cl-std chosen from the device's OpenCL C version, and
  // RAYONET_OPENCL_C_VERSION (e.g. 120) for kernels that use 2.0 built-ins when present.
  const std::string& base_options() const { return base_options_; }

  // Path of the disk entry for a source and options (empty when the disk cache is off).
  std::string disk_entry_path(const std::string& source, const std::string& options) const;

  ProgramCacheStats stats() const;

 private:
  struct Build;  // one program compiled from source in a worker's context, for prebuild()

  cl_program build_from_source(cl_context context, const std::string& label, const std::string& source,
                               const std::string& options);
  cl_program load_from_disk(const std::string& path, const std::string& options);
  cl_program load_binary(const std::string& binary, const std::string& options);
  void store_to_disk(const std::string& path, const std::string& binary);
  // The compile-from-source notice: the banner before the first, then this program's line.
  void announce_build(const std::string& label, const std::string& options, double seconds);
  void compile_in_workers(std::vector<Build>& builds);

  cl_context context_;
  DeviceInfo device_;
  std::string disk_dir_;
  std::string base_options_;
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, cl_program> programs_;  // (source hash, options)
  std::map<std::pair<cl_program, std::string>, cl_kernel> kernels_;
  std::map<std::tuple<std::string, std::string, std::string>, cl_kernel> named_kernels_;  // (file, kernel, options)
  ProgramCacheStats stats_;
};

}  // namespace rayonet

// Compiling programs in helper processes. PoCL compiles one program at a time per process
// (its LLVM layer is behind one lock), so threads cannot spread a first run's compiles over
// the cores; processes can. An application that can serve as a worker names the command
// that starts one (the rayonet tool runs itself as `rayonet build-worker`, the Python package
// its interpreter; include/rayonet/rayonet.hpp declares these for applications); without one,
// ProgramCache::prebuild compiles on threads. A worker compiles into the disk cache the
// parent then loads from, so workers need the disk cache on.
#pragma once

#include <string>
#include <vector>

#include "runtime/device.hpp"
#include "runtime/program_cache.hpp"

namespace rayonet {

// The command (program path, then arguments) that starts a worker; the device index and
// cache folder are appended as two more arguments. Empty (the default) disables workers.
// Process-wide; set it before the first prebuild.
void set_build_worker_command(std::vector<std::string> command);
const std::vector<std::string>& build_worker_command();

// A running worker process, talked to over a socket on its stdin and stdout: a request is
// "<kernel file>\t<options>\n", the answer "ok\n" or "failed\n". Its stderr is discarded: a
// program it fails on is compiled again by the parent, which reports the compiler's log.
class BuildWorker {
 public:
  // Starts build_worker_command() for `device` and the disk cache `disk_dir`. alive() is
  // false when it could not start.
  BuildWorker(const DeviceInfo& device, const std::string& disk_dir);
  ~BuildWorker();  // closes the socket (the worker then exits) and waits for the process
  BuildWorker(const BuildWorker&) = delete;
  BuildWorker& operator=(const BuildWorker&) = delete;

  bool alive() const { return socket_ >= 0; }
  // Has the worker compile `request` into the disk cache. False when the compile failed or
  // the worker is gone (it is not asked again).
  bool compile(const ProgramRequest& request);

 private:
  void stop();
  int socket_ = -1;
  int pid_ = -1;
};

// The worker's side: answers requests on stdin and stdout until stdin closes, compiling each
// program on the device with index `device_index` into `disk_dir`. Returns the exit status.
int serve_build_requests(int device_index, const std::string& disk_dir);

}  // namespace rayonet

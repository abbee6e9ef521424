// Per-kernel timing from OpenCL profiling events. Enabled by RAYONET_PROFILE=1; the context
// prints the table to stderr when it is destroyed.
#pragma once

#include <CL/cl.h>

#include <cstddef>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace rayonet {

struct ProfileEntry {
  std::string name;
  std::size_t calls = 0;
  double total_ms = 0.0;
};

class Profiler {
 public:
  explicit Profiler(bool enabled) : enabled_(enabled) {}
  ~Profiler();
  Profiler(const Profiler&) = delete;
  Profiler& operator=(const Profiler&) = delete;

  bool enabled() const { return enabled_; }

  // Takes ownership of a profiling event of a command named `name`.
  void record(const std::string& name, cl_event event);
  // Events waiting for collect(); the caller finishes the queue before collecting.
  std::size_t pending() const;
  // Reads the times of recorded events (the queue must have finished them).
  void collect();

  // Entries by total time, largest first.
  std::vector<ProfileEntry> entries() const;
  // A table of calls, total ms and share per kernel.
  std::string table() const;

 private:
  bool enabled_;
  mutable std::mutex mutex_;
  std::vector<std::pair<std::string, cl_event>> pending_;
  std::map<std::string, ProfileEntry> totals_;
};

// True when RAYONET_PROFILE is set to something other than "0".
bool profiling_requested();

}  // namespace rayonet

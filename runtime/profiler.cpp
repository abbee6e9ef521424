#include "runtime/profiler.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "runtime/cl_error.hpp"

namespace rayonet {

bool profiling_requested() {
  const char* v = std::getenv("RAYONET_PROFILE");
  return v && *v && std::strcmp(v, "0") != 0;
}

Profiler::~Profiler() {
  for (auto& [name, ev] : pending_) clReleaseEvent(ev);
}

void Profiler::record(const std::string& name, cl_event event) {
  std::lock_guard<std::mutex> lock(mutex_);
  pending_.emplace_back(name, event);
}

std::size_t Profiler::pending() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pending_.size();
}

void Profiler::collect() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& [name, ev] : pending_) {
    cl_ulong start = 0, end = 0;
    RAYONET_CL_CHECK(clGetEventProfilingInfo(ev, CL_PROFILING_COMMAND_START, sizeof start, &start, nullptr));
    RAYONET_CL_CHECK(clGetEventProfilingInfo(ev, CL_PROFILING_COMMAND_END, sizeof end, &end, nullptr));
    clReleaseEvent(ev);
    ProfileEntry& e = totals_[name];
    e.name = name;
    e.calls++;
    e.total_ms += (end > start ? end - start : 0) * 1e-6;
  }
  pending_.clear();
}

std::vector<ProfileEntry> Profiler::entries() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<ProfileEntry> out;
  for (const auto& [name, e] : totals_) out.push_back(e);
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.total_ms > b.total_ms; });
  return out;
}

std::string Profiler::table() const {
  const auto rows = entries();
  double total = 0;
  for (const auto& r : rows) total += r.total_ms;
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "%-40s %10s %12s %8s\n", "kernel", "calls", "total ms", "share");
  out += line;
  for (const auto& r : rows) {
    std::snprintf(line, sizeof line, "%-40s %10zu %12.3f %7.1f%%\n", r.name.c_str(), r.calls, r.total_ms,
                  total > 0 ? 100.0 * r.total_ms / total : 0.0);
    out += line;
  }
  std::snprintf(line, sizeof line, "%-40s %10s %12.3f %7.1f%%\n", "total", "", total, 100.0);
  out += line;
  return out;
}

}  // namespace rayonet

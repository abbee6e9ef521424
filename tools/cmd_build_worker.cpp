// rayonet build-worker: not for users. ProgramCache::prebuild starts this tool as worker
// processes to compile programs on several cores (runtime/build_worker.hpp).
#include <unistd.h>

#include <climits>
#include <cstdlib>
#include <memory>
#include <string>

#include "runtime/build_worker.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

void add_build_worker_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("build-worker", "Compile OpenCL programs sent on stdin (used by rayonet itself)");
  cmd->group("");  // hidden from --help
  auto device_index = std::make_shared<int>(0);
  auto disk_dir = std::make_shared<std::string>();
  cmd->add_option("device_index", *device_index)->required();
  cmd->add_option("cache_dir", *disk_dir)->required();
  cmd->callback([device_index, disk_dir] { std::exit(serve_build_requests(*device_index, *disk_dir)); });
}

void use_this_tool_as_build_worker() {
  char path[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", path, sizeof path - 1);
  if (n <= 0) return;  // prebuild then compiles on threads
  set_build_worker_command({std::string(path, static_cast<std::size_t>(n)), "build-worker"});
}

}  // namespace rayonet::tools

#include "runtime/kernel_sources.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "runtime/error.hpp"
#include "runtime/kernel_sources_embedded.hpp"

namespace rayonet {

static std::string raw_source(const std::string& name) {
  if (const char* dir = std::getenv("RAYONET_KERNEL_DIR"); dir && *dir) {
    const std::filesystem::path path = std::filesystem::path(dir) / name;
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error("kernel source '" + path.string() + "' not found (RAYONET_KERNEL_DIR is set)");
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }
  for (std::size_t i = 0; i < embedded::kernel_file_count; ++i)
    if (name == embedded::kernel_files[i].name)
      return std::string(embedded::kernel_files[i].data, embedded::kernel_files[i].size);
  throw Error("kernel source '" + name + "' is not embedded in this build");
}

static std::string expand(const std::string& name, std::set<std::string>& seen) {
  if (!seen.insert(name).second) return "";  // each file once, like #pragma once
  static const std::regex include_line(R"re(^\s*#\s*include\s*"([^"]+)"\s*$)re");
  std::istringstream in(raw_source(name));
  std::ostringstream out;
  std::string line;
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_match(line, m, include_line))
      out << expand(m[1].str(), seen);
    else
      out << line << '\n';
  }
  return out.str();
}

std::string kernel_source(const std::string& name) {
  std::set<std::string> seen;
  return expand(name, seen);
}

std::vector<std::string> kernel_source_names() {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < embedded::kernel_file_count; ++i) names.emplace_back(embedded::kernel_files[i].name);
  return names;
}

}  // namespace rayonet

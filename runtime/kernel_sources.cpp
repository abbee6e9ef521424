#include "runtime/kernel_sources.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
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

// The file named by a line of the form `#include "name"` (spaces allowed), else "".
static std::string included_file(const std::string& line) {
  std::size_t i = line.find_first_not_of(" \t");
  if (i == std::string::npos || line[i] != '#') return "";
  i = line.find_first_not_of(" \t", i + 1);
  if (i == std::string::npos || line.compare(i, 7, "include") != 0) return "";
  const std::size_t open = line.find_first_not_of(" \t", i + 7);
  if (open == std::string::npos || line[open] != '"') return "";
  const std::size_t close = line.find('"', open + 1);
  if (close == std::string::npos || line.find_first_not_of(" \t\r", close + 1) != std::string::npos) return "";
  return line.substr(open + 1, close - open - 1);
}

static std::string expand(const std::string& name, std::set<std::string>& seen) {
  if (!seen.insert(name).second) return "";  // each file once, like #pragma once
  std::istringstream in(raw_source(name));
  std::ostringstream out;
  std::string line;
  while (std::getline(in, line)) {
    const std::string included = included_file(line);
    if (!included.empty())
      out << expand(included, seen);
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

// The integer conversions of the op wrappers: shapes are std::int64_t, kernels index with
// int and global work sizes are std::size_t. Both casts are checked, so a size that does not
// fit fails with an Error instead of wrapping.
#pragma once

#include <climits>
#include <cstddef>
#include <cstdint>
#include <string>

#include "runtime/error.hpp"

namespace rayonet {

// v as a kernel's int argument.
inline int to_int(std::int64_t v) {
  if (v < INT_MIN || v > INT_MAX) throw Error("kernel argument " + std::to_string(v) + " does not fit in an int");
  return static_cast<int>(v);
}

// v, a count, as a global or local work size.
inline std::size_t to_size(std::int64_t v) {
  if (v < 0) throw Error("work size " + std::to_string(v) + " is negative");
  return static_cast<std::size_t>(v);
}

}  // namespace rayonet

// Shape checks shared by the op wrappers (the NCHW image ops, CBN); each Error names the op
// and the argument.
#pragma once

#include <string>

#include "core/tensor.hpp"

namespace rayonet::detail {

// shape is [N, C, H, W] with every dimension at least 1.
inline void check_nchw(const char* op, const char* name, const Shape& shape) {
  if (shape.size() != 4)
    throw Error(std::string(op) + ": " + name + " must have 4 dimensions, got " + shape_string(shape));
  for (std::int64_t d : shape)
    if (d <= 0) throw Error(std::string(op) + ": " + name + " is empty: " + shape_string(shape));
}

inline void check_shape(const char* op, const char* name, const Shape& got, const Shape& want) {
  if (got != want)
    throw Error(std::string(op) + ": " + name + " is " + shape_string(got) + ", expected " + shape_string(want));
}

}  // namespace rayonet::detail

// A tensor's shape, apart from the device tensor (core/tensor.hpp), so that the file readers
// and other host-only code use shapes without the OpenCL runtime.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace rayonet {

using Shape = std::vector<std::int64_t>;

std::int64_t shape_numel(const Shape& shape);  // throws Error on a negative or overflowing shape
std::string shape_string(const Shape& shape);  // "[2, 3, 4]"

}  // namespace rayonet

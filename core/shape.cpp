#include "core/shape.hpp"

#include <limits>

#include "runtime/error.hpp"

namespace rayonet {

std::int64_t shape_numel(const Shape& shape) {
  std::int64_t n = 1;
  for (std::int64_t d : shape) {
    if (d < 0) throw Error("negative dimension in shape " + shape_string(shape));
    if (d > 0 && n > std::numeric_limits<std::int64_t>::max() / d)
      throw Error("shape " + shape_string(shape) + " has more than 2^63 elements");
    n *= d;
  }
  return n;
}

std::string shape_string(const Shape& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

}  // namespace rayonet

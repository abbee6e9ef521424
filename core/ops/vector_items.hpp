#pragma once

#include <cstdint>

namespace rayonet {

// The kernels that include kernels/vector_io.cl without a -DVEC option give each work-item
// its default VEC neighbouring floats; their launches have one work-item per kVectorFloats.
constexpr std::int64_t kVectorFloats = 8;

// Work-items that cover `floats` neighbouring floats.
inline std::int64_t vector_items(std::int64_t floats) { return (floats + kVectorFloats - 1) / kVectorFloats; }

}  // namespace rayonet

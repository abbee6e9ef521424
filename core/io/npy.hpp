// numpy's .npy arrays (https://numpy.org/doc/stable/reference/generated/numpy.lib.format.html):
// the magic "\x93NUMPY", a format version (1.0, 2.0 or 3.0), a little-endian header length
// (2 bytes in 1.0, 4 bytes after), a Python dict literal {'descr': ..., 'fortran_order': ...,
// 'shape': (...)} padded with spaces and a newline, then the raw array data.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/shape.hpp"

namespace rayonet {

// The element types read: little-endian floats and integers, bytes and booleans.
enum class NpyType { F16, F32, F64, I32, I64, U8, Bool };

// One array on the host, always in C (row-major) order: Fortran-order files are transposed on
// load. Floating types are converted to float in `values` (F64 is rounded), I32 and I64 are
// kept in `ints`, U8 and Bool (0 or 1) in `bytes`.
struct NpyArray {
  NpyType type = NpyType::F32;
  std::string descr;  // the dtype as the file names it, e.g. "<f2"
  Shape shape;        // {} for a 0-d array (one element)
  std::vector<float> values;
  std::vector<std::int64_t> ints;
  std::vector<std::uint8_t> bytes;

  std::int64_t numel() const { return shape_numel(shape); }
  bool is_float() const { return type == NpyType::F16 || type == NpyType::F32 || type == NpyType::F64; }
};

// Parses a whole .npy file held in memory. `source` names it in every error, e.g. "'a.npy'" or
// "'points.npz' array 'points'". Errors: bad magic or version, a header that is not the dict
// numpy writes (exactly the keys descr, fortran_order and shape), big-endian, object or
// structured dtypes and any other dtype not listed above, data shorter or longer than the
// shape needs.
NpyArray parse_npy(const std::string& data, const std::string& source);

// Reads and parses a .npy file; errors name the path.
NpyArray load_npy(const std::string& path);

}  // namespace rayonet

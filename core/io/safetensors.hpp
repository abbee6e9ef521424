// safetensors files (https://github.com/huggingface/safetensors): an 8-byte little-endian
// header length, a JSON header {name: {dtype, shape, data_offsets}, "__metadata__": {...}},
// then the raw little-endian tensor bytes. Readable by PyTorch's safetensors package.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/shape.hpp"

namespace rayonet {

enum class DType { F32, F16, I64, U8 };

std::string dtype_name(DType d);  // "F32", "F16", "I64", "U8"

// A tensor on the host. Floating tensors keep their values in `values` (F16 is converted to
// and from float on load and save); I64 tensors keep theirs in `ints`, U8 tensors (raw bytes,
// e.g. bit-packed occupancies) in `bytes`.
struct HostTensor {
  std::string name;
  DType dtype = DType::F32;
  Shape shape;
  std::vector<float> values;
  std::vector<std::int64_t> ints;
  std::vector<std::uint8_t> bytes = {};  // the initialiser keeps 5-member aggregate inits warning-free

  std::int64_t numel() const { return shape_numel(shape); }
};

struct TensorFile {
  std::map<std::string, std::string> metadata;
  std::vector<HostTensor> tensors;  // in file order

  // nullptr when absent.
  const HostTensor* find(const std::string& name) const;
};

// Writes atomically (see atomic_file.hpp), with a checksum of header and data in the metadata
// ("rayonet_checksum"). Throws Error on duplicate names or when values do not match shapes.
void save_safetensors(const std::string& path, const TensorFile& file);

// Reads and validates the whole file: header length, JSON, dtypes, shapes, offsets tiling the
// data area, and the checksum where there is one (rayonet's files; not returned as metadata).
// A corrupt file throws Error naming the path and the problem; it never crashes.
TensorFile load_safetensors(const std::string& path);

}  // namespace rayonet

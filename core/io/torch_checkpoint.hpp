// PyTorch checkpoints (torch.save) read without Python: the zip format of PyTorch >= 1.6
// (archive/data.pkl plus one archive/data/<key> member per storage, read with libzip) and the
// legacy format of earlier versions (magic number, protocol, sys_info and main pickles, then
// the storage keys and raw storages). The pickles go through the restricted unpickler
// (pickle.hpp), which allows only what a state_dict needs: collections.OrderedDict,
// torch._utils._rebuild_tensor_v2 / _rebuild_parameter, torch.<Type>Storage, and plain
// dicts, lists, tuples, numbers, strings, booleans and None. Layout facts:
// ../shared/docs/TORCH_CHECKPOINTS.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/io/pickle.hpp"
#include "core/io/safetensors.hpp"

namespace rayonet {

class TorchCheckpoint {
 public:
  // The unpickled object: a dict for a state_dict or an Occupancy Networks checkpoint. Tensors
  // appear in it as Opaque values tagged "tensor".
  const PickleValue& root() const { return *root_; }
  const std::string& source() const { return source_; }

  static bool is_tensor(const PickleValue& v) { return v.kind == PickleValue::Kind::Opaque && v.text == "tensor"; }
  // The tensor `v` stands for, made contiguous from its storage, offset, sizes and strides:
  // F32 from float, half, bfloat16 and double storages, I64 from integer and bool ones.
  HostTensor tensor(const PickleValue& v, const std::string& name) const;
  // The entries of `dict` (a state_dict) as tensors in file order; an Error names an entry whose
  // key is not a string or whose value is not a tensor.
  TensorFile tensors(const PickleValue& dict) const;

 private:
  friend class TorchCheckpointReader;  // torch_checkpoint.cpp

  // What the reader builds while unpickling.
  struct Storage {
    std::string key;
    std::string type;  // "FloatStorage", ...
    std::uint64_t numel = 0;
    std::string bytes;  // numel elements, little-endian; filled once the data has been read
  };
  struct View {
    std::size_t storage = 0;
    std::int64_t offset = 0;
    Shape size;
    std::vector<std::int64_t> stride;
  };

  std::string source_;
  PickleArena arena_;
  const PickleValue* root_ = nullptr;
  std::vector<Storage> storages_;
  std::vector<View> views_;
};

// Reads a checkpoint file; Errors name the file and the problem (refused global or opcode,
// truncation, a storage larger than the file, a tensor view outside its storage).
TorchCheckpoint read_torch_checkpoint(const std::string& path);
// The same over the file's bytes; `source` names them in errors.
TorchCheckpoint read_torch_checkpoint_bytes(std::string bytes, const std::string& source);

}  // namespace rayonet

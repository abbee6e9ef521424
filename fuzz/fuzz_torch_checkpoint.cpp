// read_torch_checkpoint on arbitrary bytes (zip or legacy torch.save), then every tensor of
// the root dict and of each dict inside it made contiguous, as `rayonet import` does with
// the state_dict it picks. Only rayonet::Error may come out.
#include "core/io/torch_checkpoint.hpp"
#include "runtime/error.hpp"

namespace {

void read_tensors(const rayonet::TorchCheckpoint& checkpoint, const rayonet::PickleValue& dict) {
  try {
    checkpoint.tensors(dict);
  } catch (const rayonet::Error&) {  // one bad entry: the other dicts are still read
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const rayonet::TorchCheckpoint checkpoint = rayonet::read_torch_checkpoint_bytes(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz input");
    const rayonet::PickleValue& root = checkpoint.root();
    if (root.kind != rayonet::PickleValue::Kind::Dict) return 0;
    read_tensors(checkpoint, root);
    for (const auto& [key, value] : root.entries)
      if (value->kind == rayonet::PickleValue::Kind::Dict) read_tensors(checkpoint, *value);
  } catch (const rayonet::Error&) {
  }
  return 0;
}

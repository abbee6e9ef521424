// load_train_config (the training config JSON, with its model section) on arbitrary bytes:
// only rayonet::Error may come out.
#include "core/train/train_config.hpp"
#include "fuzz/fuzz_input.hpp"
#include "runtime/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rayonet::fuzz::write_input("config.json", data, size);
  try {
    rayonet::load_train_config(path).validate();
  } catch (const rayonet::Error&) {
  }
  return 0;
}

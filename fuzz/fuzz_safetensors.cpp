// load_safetensors on arbitrary bytes: only rayonet::Error may come out.
#include "core/io/safetensors.hpp"
#include "fuzz/fuzz_input.hpp"
#include "runtime/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rayonet::fuzz::write_input("input.safetensors", data, size);
  try {
    rayonet::load_safetensors(path);
  } catch (const rayonet::Error&) {
  }
  return 0;
}

// load_npy on arbitrary bytes: only rayonet::Error may come out.
#include "core/io/npy.hpp"
#include "fuzz/fuzz_input.hpp"
#include "runtime/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rayonet::fuzz::write_input("input.npy", data, size);
  try {
    rayonet::load_npy(path);
  } catch (const rayonet::Error&) {
  }
  return 0;
}

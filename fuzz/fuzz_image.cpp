// read_image as the data loader and evaluation call it (decode, then resize to the network's
// input size) on arbitrary bytes: only rayonet::Error may come out.
#include "core/io/image.hpp"
#include "fuzz/fuzz_input.hpp"
#include "runtime/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rayonet::fuzz::write_input("input.png", data, size);
  try {
    rayonet::read_image(path, 224);
  } catch (const rayonet::Error&) {
  }
  return 0;
}

// NpzFile on arbitrary bytes: open the archive and read every array it lists, as the ONet
// layout reader does. Only rayonet::Error may come out.
#include "core/io/npz.hpp"
#include "fuzz/fuzz_input.hpp"
#include "runtime/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rayonet::fuzz::write_input("input.npz", data, size);
  try {
    const rayonet::NpzFile npz(path);
    for (const std::string& name : npz.names()) {
      try {
        npz.read(name);
      } catch (const rayonet::Error&) {  // one corrupt member: the others are still read
      }
    }
  } catch (const rayonet::Error&) {
  }
  return 0;
}

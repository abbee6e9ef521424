// read_mesh on arbitrary bytes. The first byte chooses the format (its value modulo 4: OBJ,
// OFF, PLY, STL), since read_mesh picks the reader by extension; the rest is the file. Only
// rayonet::Error may come out.
#include <array>

#include "core/geometry/mesh_io.hpp"
#include "fuzz/fuzz_input.hpp"
#include "runtime/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const std::array<const char*, 4> kNames = {"input.obj", "input.off", "input.ply", "input.stl"};
  const std::string path = rayonet::fuzz::write_input(kNames[data[0] % 4], data + 1, size - 1);
  try {
    rayonet::read_mesh(path);
  } catch (const rayonet::Error&) {
  }
  return 0;
}

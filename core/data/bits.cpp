// pack_bits and unpack_bits (declared in prepare.hpp) apart from prepare, so that the dataset
// reader links without the renderer (fuzz/CMakeLists.txt).
#include "core/data/prepare.hpp"

#include "runtime/error.hpp"

namespace rayonet::data {

std::vector<std::uint8_t> pack_bits(const std::vector<std::uint8_t>& bits) {
  std::vector<std::uint8_t> packed((bits.size() + 7) / 8, 0);
  for (std::size_t i = 0; i < bits.size(); ++i)
    if (bits[i]) packed[i / 8] = static_cast<std::uint8_t>(packed[i / 8] | (0x80u >> (i % 8)));
  return packed;
}

std::vector<std::uint8_t> unpack_bits(const std::vector<std::uint8_t>& packed, std::size_t count) {
  if (count > 8 * packed.size()) throw Error("unpack_bits: " + std::to_string(count) + " bits from " +
                                             std::to_string(packed.size()) + " bytes");
  std::vector<std::uint8_t> bits(count);
  for (std::size_t i = 0; i < count; ++i) bits[i] = (packed[i / 8] >> (7 - i % 8)) & 1u;
  return bits;
}

}  // namespace rayonet::data

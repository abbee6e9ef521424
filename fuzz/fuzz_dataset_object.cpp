// The prepared-object loaders (load_object_rays, load_eval_ground_truth) with one of the
// object's files replaced by arbitrary bytes: the first byte chooses which (its value modulo
// 5, in the order of kObjectFiles), the rest is the file; the other files are valid, so the
// loaders' cross-checks between files are reached. Only rayonet::Error may come out.
#include <fstream>
#include <iterator>

#include "core/data/dataset.hpp"
#include "fuzz/dataset_object.hpp"
#include "fuzz/fuzz_input.hpp"
#include "runtime/error.hpp"

namespace {

struct ValidObject {
  rayonet::data::DatasetObject object{"category", "model", (rayonet::fuzz::input_dir() / "object").string()};
  std::array<std::string, rayonet::fuzz::kObjectFiles.size()> bytes;

  ValidObject() {
    std::filesystem::create_directories(object.dir);
    rayonet::fuzz::write_valid_object(object.dir);
    for (std::size_t i = 0; i < bytes.size(); ++i) {
      std::ifstream in(object.dir + "/" + rayonet::fuzz::kObjectFiles[i], std::ios::binary);
      bytes[i].assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
  }

  void write(std::size_t file, const char* data, std::size_t size) const {
    std::ofstream out(object.dir + "/" + rayonet::fuzz::kObjectFiles[file], std::ios::binary | std::ios::trunc);
    out.write(data, static_cast<std::streamsize>(size));
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const ValidObject valid;
  const std::size_t file = data[0] % valid.bytes.size();
  valid.write(file, reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    rayonet::data::load_object_rays(valid.object);
  } catch (const rayonet::Error&) {
  }
  try {
    rayonet::data::load_eval_ground_truth(valid.object);
  } catch (const rayonet::Error&) {
  }
  valid.write(file, valid.bytes[file].data(), valid.bytes[file].size());
  return 0;
}

// Writes the generated seed corpora of the fuzz targets (fuzz/corpus/README.md) into OUT_DIR:
// small valid files made with rayonet's own writers, and a few hostile ones.
//   write_fuzz_corpus OUT_DIR
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>

#include "core/geometry/mesh_io.hpp"
#include "core/io/image.hpp"
#include "core/io/safetensors.hpp"
#include "core/train/train_config.hpp"
#include "fuzz/dataset_object.hpp"
#include "runtime/error.hpp"

namespace fs = std::filesystem;
using namespace rayonet;

namespace {

void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A file of `reader`'s corpus whose first byte chooses the format or file (fuzz_mesh,
// fuzz_dataset_object).
void write_chosen(const fs::path& path, int choice, const std::string& bytes) {
  write_bytes(path, std::string(1, static_cast<char>(choice)) + bytes);
}

std::string safetensors_header(const std::string& json) {
  const std::uint64_t length = json.size();
  return std::string(reinterpret_cast<const char*>(&length), 8) + json;
}

void safetensors(const fs::path& dir) {
  TensorFile file;
  file.metadata = {{"format", "pt"}};
  file.tensors = {{"w", DType::F32, {2, 3}, {1, 2, 3, 4, 5, 6}, {}},
                  {"h", DType::F16, {2}, {0.5f, -2.0f}, {}},
                  {"step", DType::I64, {}, {}, {7}},
                  {"bits", DType::U8, {3}, {}, {}, {1, 2, 255}}};
  save_safetensors((dir / "mixed.safetensors").string(), file);
  save_safetensors((dir / "empty.safetensors").string(), TensorFile{});
  write_bytes(dir / "header_longer_than_file", safetensors_header("{}").replace(0, 1, "\xff"));
  write_bytes(dir / "shape_2_31_squared",
              safetensors_header(R"({"x":{"dtype":"F32","shape":[2147483648,2147483648],"data_offsets":[0,4]}})") +
                  std::string(4, '\0'));
}

void image(const fs::path& dir) {
  Image rgb(8, 6);
  for (std::size_t i = 0; i < rgb.rgb.size(); ++i) rgb.rgb[i] = static_cast<float>(i % 256) / 255.0f;
  write_image((dir / "rgb8.png").string(), rgb);
  write_image((dir / "rgb8.jpg").string(), rgb);
  // Other layouts read_image accepts: 16-bit grey, 8-bit RGBA.
  std::vector<unsigned char> bytes;
  cv::imencode(".png", cv::Mat(4, 5, CV_16UC1, cv::Scalar(30000)), bytes);
  write_bytes(dir / "grey16.png", std::string(bytes.begin(), bytes.end()));
  cv::imencode(".png", cv::Mat(3, 3, CV_8UC4, cv::Scalar(10, 20, 30, 128)), bytes);
  write_bytes(dir / "rgba8.png", std::string(bytes.begin(), bytes.end()));
  std::string huge = read_bytes(dir / "rgb8.png");
  huge.replace(16, 8, std::string("\x00\x01\x86\xa0\x00\x01\x86\xa0", 8));  // IHDR 100000 x 100000
  write_bytes(dir / "png_100000_squared", huge);
}

void mesh(const fs::path& dir) {
  TriangleMesh tetra;
  tetra.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tetra.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  const char* kExtensions[] = {".obj", ".off", ".ply"};  // fuzz_mesh's choices 0, 1, 2
  for (int choice = 0; choice < 3; ++choice) {
    const fs::path tmp = dir / (std::string("tetra") + kExtensions[choice]);
    write_mesh(tmp.string(), tetra);
    write_chosen(dir / (std::string("tetra_") + (kExtensions[choice] + 1)), choice, read_bytes(tmp));
    fs::remove(tmp);
  }
  write_chosen(dir / "quad_obj", 0, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\n");
  write_chosen(dir / "tri_ply_ascii", 2,
               "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
               "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  write_chosen(dir / "tri_stl_ascii", 3,
               "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\n"
               "endfacet\nendsolid t\n");
  write_chosen(dir / "off_2_40_faces", 1, "OFF\n3 1099511627776 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  write_chosen(dir / "ply_4e9_vertices", 2,
               "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
               "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
               "end_header\n");
}

void train_config(const fs::path& dir) {
  write_bytes(dir / "defaults.json", to_json_text(TrainConfig{}));
  TrainConfig tiny;
  tiny.model = ModelConfig::tiny();
  tiny.train.batch_images = 2;
  write_bytes(dir / "tiny.json", to_json_text(tiny));
  write_bytes(dir / "unknown_key.json", R"({"train": {"lr": 0.001, "lrr": 1}})");
}

void dataset_object(const fs::path& dir) {
  const fs::path object = dir / "object.tmp";
  fs::create_directories(object);
  fuzz::write_valid_object(object.string());
  for (std::size_t i = 0; i < fuzz::kObjectFiles.size(); ++i)
    write_chosen(dir / (std::string("valid_") + fuzz::kObjectFiles[i]), static_cast<int>(i),
                 read_bytes(object / fuzz::kObjectFiles[i]));
  fs::remove_all(object);
  write_chosen(dir / "meta_huge_samples", 0,
               R"({"format_version": 1, "views": 2, "rays_per_view": 3, "samples_per_ray": 2147483647,)"
               R"( "eval_points": 9, "surface_points": 4})");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: write_fuzz_corpus OUT_DIR\n";
    return 2;
  }
  try {
    const fs::path out = argv[1];
    const std::pair<const char*, void (*)(const fs::path&)> kReaders[] = {
        {"safetensors", safetensors}, {"image", image}, {"mesh", mesh}, {"train_config", train_config},
        {"dataset_object", dataset_object}};
    for (const auto& [name, write] : kReaders) {
      fs::create_directories(out / name);
      write(out / name);
    }
  } catch (const Error& e) {
    std::cerr << "write_fuzz_corpus: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

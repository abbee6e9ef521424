// rayonet reconstruct IMAGE|FOLDER... -o OUT [--model M] [--resolution S] [--threshold T]
//   [--format glb|obj|ply|off] [--preview PNG] [--scale s]: single-image 3D reconstruction.
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "core/api/mesh_conversion.hpp"
#include "core/geometry/camera.hpp"
#include "core/geometry/preview.hpp"
#include "rayonet/rayonet.hpp"
#include "runtime/error.hpp"
#include "tools/commands.hpp"
#include "tools/progress.hpp"

namespace rayonet::tools {

namespace fs = std::filesystem;

namespace {

struct ReconstructArgs {
  std::vector<std::string> inputs;
  std::string output;
  std::string model;
  std::string format;
  std::string preview;
  ReconstructOptions options;
};

const std::set<std::string> kMeshFormats = {"glb", "obj", "ply", "off"};
// What read_image decodes (core/io/image.hpp).
const std::set<std::string> kImageExtensions = {".png", ".jpg", ".jpeg"};

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

// Files named on the command line, and the images inside folders (sorted).
std::vector<fs::path> expand_inputs(const std::vector<std::string>& inputs) {
  std::vector<fs::path> files;
  for (const auto& in : inputs) {
    if (fs::is_directory(in)) {
      std::vector<fs::path> found;
      for (const auto& e : fs::directory_iterator(in))
        if (e.is_regular_file() && kImageExtensions.count(lower(e.path().extension().string()))) found.push_back(e.path());
      std::sort(found.begin(), found.end());
      if (found.empty()) throw Error("no images in folder '" + in + "'");
      files.insert(files.end(), found.begin(), found.end());
    } else {
      files.emplace_back(in);
    }
  }
  return files;
}

// The mesh format: --format, else the single output's extension, else obj. An extension that
// --format contradicts is an error rather than a misnamed file.
std::string mesh_format(const ReconstructArgs& args, bool many) {
  const std::string ext = many ? "" : lower(fs::path(args.output).extension().string());
  const std::string named = kMeshFormats.count(ext.empty() ? "" : ext.substr(1)) ? ext.substr(1) : "";
  if (!args.format.empty()) {
    if (!named.empty() && named != args.format)
      throw Error("the output '" + args.output + "' is named ." + named + " but --format says " + args.format);
    return args.format;
  }
  if (!named.empty()) return named;
  if (!ext.empty())
    throw Error("unknown mesh format '" + ext + "' of '" + args.output + "' (use .glb, .obj, .ply, .off or --format)");
  return "obj";
}

void run_reconstruct(const GlobalOptions& global, const ReconstructArgs& args) {
  const std::vector<fs::path> images = expand_inputs(args.inputs);
  const bool many = images.size() > 1;
  const std::string format = mesh_format(args, many);
  // A single output whose name does not say the format gets the format's extension.
  const std::string single_output =
      lower(fs::path(args.output).extension().string()) == "." + format ? args.output : args.output + "." + format;
  if (many) fs::create_directories(args.output);
  if (many && !args.preview.empty()) fs::create_directories(args.preview);

  const std::string model = args.model.empty() ? default_model_path() : args.model;
  Reconstructor reconstructor(model, global.device);
  std::fprintf(stderr, "model %s on %s\n", model.c_str(), reconstructor.device_name().c_str());

  int failed = 0;
  for (std::size_t i = 0; i < images.size(); ++i) {
    const fs::path& image = images[i];
    const std::string stem = image.stem().string();
    const std::string mesh_path = many ? (fs::path(args.output) / (stem + "." + format)).string() : single_output;
    try {
      const std::int64_t rays = std::int64_t{args.options.resolution} * args.options.resolution;
      ProgressBar bar("[" + std::to_string(i + 1) + "/" + std::to_string(images.size()) + "] " + stem + " rays", rays);
      const ReconstructionResult r = reconstructor.reconstruct(
          image.string(), args.options, [&](std::int64_t done, std::int64_t) { bar.update(done); });
      r.write_mesh(mesh_path);
      if (!args.preview.empty()) {
        const std::string png = many ? (fs::path(args.preview) / (stem + ".png")).string() : args.preview;
        write_preview(png, to_triangle_mesh(r.mesh),
                      Camera::shapenet(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()));
      }
      std::printf("%s -> %s: %zu vertices, %zu faces (network %.0f ms, meshing %.0f ms)%s\n", image.string().c_str(),
                  mesh_path.c_str(), r.mesh.vertices.size(), r.mesh.faces.size(), r.network_ms, r.meshing_ms,
                  r.mesh.empty() ? " [empty: nothing above the threshold]" : "");
    } catch (const Error& e) {
      ++failed;
      std::fprintf(stderr, "rayonet: error: %s: %s\n", image.string().c_str(), e.what());
    }
  }
  if (failed) throw Error(std::to_string(failed) + " of " + std::to_string(images.size()) + " images failed");
}

}  // namespace

void add_reconstruct_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd = app.add_subcommand("reconstruct", "Reconstruct a mesh from each image (a folder: every image in it)");
  auto args = std::make_shared<ReconstructArgs>();
  cmd->add_option("images", args->inputs, "Image files or folders of images")->required();
  cmd->add_option("-o,--output", args->output, "Mesh file (one image) or folder (several)")->required();
  cmd->add_option("--model", args->model, "Model checkpoint (.safetensors; default: the bundled model)")->check(CLI::ExistingFile);
  cmd->add_option("--resolution", args->options.resolution, "S: S x S rays")->check(CLI::Range(2, 1024));
  cmd->add_option("--grid", args->options.grid_size, "Regular grid size for marching cubes")->check(CLI::Range(2, 1024));
  cmd->add_option("--threshold", args->options.threshold, "Occupancy probability threshold")->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--scale", args->options.scale, "s, camera distance over focal length (default: the model's)");
  cmd->add_option("--cutout", args->options.cutout,
                  "Cut the object out of a photo with GrabCut and centre it as in the training renders: none, "
                  "rect (seeded by a rectangle 5% inside the image) or border (a 5% frame is background)")
      ->transform(CLI::CheckedTransformer(
          std::map<std::string, Cutout>{{"none", Cutout::None}, {"rect", Cutout::Rect}, {"border", Cutout::Border}},
          CLI::ignore_case));
  cmd->add_option("--format", args->format,
                  "glb (glTF 2.0 binary, y-up), obj, ply or off (default: from the output name; obj for folders)")
      ->transform(CLI::IsMember(kMeshFormats, CLI::ignore_case));
  cmd->add_option("--preview", args->preview, "PNG preview of the mesh (a folder for several images)");
  cmd->callback([&global, args] { run_reconstruct(global, *args); });
}

}  // namespace rayonet::tools

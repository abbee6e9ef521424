// The public API of include/rayonet/rayonet.hpp over core/inference/reconstruct.
#include <optional>
#include <utility>

#include "core/api/mesh_conversion.hpp"
#include "core/geometry/mesh_io.hpp"
#include "core/inference/cutout.hpp"
#include "core/inference/reconstruct.hpp"
#include "core/io/image.hpp"
#include "core/model/checkpoint.hpp"
#include "core/model/network_programs.hpp"
#include "rayonet/rayonet.hpp"

namespace rayonet {

void ReconstructionResult::write_mesh(const std::string& path) const {
  rayonet::write_mesh(path, to_triangle_mesh(mesh));
}

struct Reconstructor::Impl {
  Impl(const std::string& model_path, const std::string& device)
      : ctx(device), net(ctx, checkpoint_config(model_path), Gradients::None) {
    load_checkpoint(ctx, model_path, net.weights());
    ctx.programs().prebuild(inference_programs(ctx.profile()));
    inference.emplace(ctx, net);  // packs the loaded weights
  }

  ReconstructionResult run(const Image& image, const ReconstructOptions& options, const ProgressCallback& progress) {
    const ModelConfig& c = net.config();
    // The network takes a square render on white: a photo is padded to a square (not
    // stretched), a cut-out object recentred and scaled as in the renders.
    Image input;
    if (options.cutout == Cutout::None) {
      input = pad_to_square(image);
    } else {
      PixelBox box;
      const Image cut = cut_out_object(image, options.cutout, &box);
      input = frame_object(cut, box);
    }
    Reconstruction r = rayonet::reconstruct(ctx, *inference, to_planar_rgb(resize_image(input, c.image_size, c.image_size)),
                                            options, progress);
    ReconstructionResult out;
    out.resolution = options.resolution;
    out.samples = c.samples;
    out.depth_min = c.depth_min;
    out.depth_max = c.depth_max;
    out.probabilities = std::move(r.probabilities);
    out.mesh = to_public_mesh(r.mesh);
    out.network_ms = r.network_ms;
    out.meshing_ms = r.meshing_ms;
    return out;
  }

  Context ctx;
  RayONet net;  // uses ctx, so it comes after it
  std::optional<InferenceNetwork> inference;  // of net's weights once loaded
};

Reconstructor::Reconstructor(const std::string& model_path, const std::string& device)
    : impl_(std::make_unique<Impl>(model_path, device)) {}
Reconstructor::~Reconstructor() = default;
Reconstructor::Reconstructor(Reconstructor&&) noexcept = default;
Reconstructor& Reconstructor::operator=(Reconstructor&&) noexcept = default;

std::string Reconstructor::device_name() const { return impl_->ctx.device().name; }

int Reconstructor::image_size() const { return impl_->net.config().image_size; }

ReconstructionResult Reconstructor::reconstruct(const std::string& image_path, const ReconstructOptions& options,
                                                const ProgressCallback& progress) {
  return impl_->run(read_image(image_path), options, progress);
}

ReconstructionResult Reconstructor::reconstruct(const std::vector<float>& planar_rgb, int width, int height,
                                                const ReconstructOptions& options, const ProgressCallback& progress) {
  return impl_->run(from_planar_rgb(planar_rgb, width, height), options, progress);
}

}  // namespace rayonet

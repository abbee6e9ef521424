// Image to mesh (SPEC.md section 3): the network queried on an S x S grid of rays, streamed
// through the device in fixed-size ray batches in eval mode; the frustum of occupancy
// probabilities resampled to a regular grid; marching cubes at the threshold. The mesh is in
// the camera frame of the input image.
#pragma once

#include <functional>
#include <vector>

#include "core/geometry/mesh.hpp"
#include "core/model/decoder_inference.hpp"
#include "core/model/encoder_inference.hpp"
#include "core/model/rayonet.hpp"
#include "rayonet/reconstruct_options.hpp"

namespace rayonet {

// A network prepared for reconstruction, once, then used for every image it reconstructs:
// the encoder's batch norms folded into its convolutions (EncoderInference), the decoder's
// weights packed and the values its conditional batch norms fold copied (DecoderInference).
// The network's weights must not change while it is in use.
struct InferenceNetwork {
  InferenceNetwork(Context& ctx, RayONet& network)
      : net(network), encoder(ctx, network.weights()), decoder(ctx, network.weights()) {}
  RayONet& net;
  EncoderInference encoder;
  DecoderInference decoder;
};

struct Reconstruction {
  std::vector<float> probabilities;  // [S * S rays (v * S + u), M]
  TriangleMesh mesh;
  double network_ms = 0, meshing_ms = 0;  // network = encoder + decoder, meshing = resample + marching
  double encoder_ms = 0, decoder_ms = 0, resample_ms = 0, marching_ms = 0;
};

// The network part of reconstruct(): the encoder once, then the S x S rays through the
// mixer and decoder in options.ray_batch batches, eval mode. Returns the occupancy
// probabilities [S * S rays (v * S + u), M]. image and progress as for reconstruct().
// `rayonet bench model` times this function. encoder_ms, when given, receives the encoder's
// time; skip_counts, when given, the decoder's dense and done FLOPs (slower: for statistics).
std::vector<float> query_frustum(Context& ctx, InferenceNetwork& net, const std::vector<float>& image,
                                 const ReconstructOptions& options = {},
                                 const std::function<void(std::int64_t, std::int64_t)>& progress = {},
                                 double* encoder_ms = nullptr, DecoderInference::SkipCounts* skip_counts = nullptr);

// image: planar RGB [3, image_size, image_size] in [0, 1] (core/io/image's to_planar_rgb).
// progress(done, total) is called after each ray batch when given.
Reconstruction reconstruct(Context& ctx, InferenceNetwork& net, const std::vector<float>& image,
                           const ReconstructOptions& options = {},
                           const std::function<void(std::int64_t, std::int64_t)>& progress = {});

}  // namespace rayonet

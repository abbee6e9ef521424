// The image encoder H of Ray-ONet (SPEC section 1): image -> (z, C), forward in train or eval
// mode and backward, on the parameters "encoder.*" of ModelWeights.
//   x = ImageNet-normalised image; f0 = relu(bn1(conv1(x))) ("Conv64", S/2);
//   f1..f4 = layer1..layer4(maxpool(f0)) (torchvision ResNet-18 BasicBlocks);
//   z = fc_global(fc(avgpool(f4)));
//   C = conv_local(concat(f0, up(f1), up(f2), up(f3))), up = bilinear to S/2, align_corners=True.
#pragma once

#include <array>
#include <vector>

#include "core/model/weights.hpp"
#include "core/ops/batchnorm.hpp"
#include "core/ops/sparse_sample.hpp"
#include "core/tensor.hpp"

namespace rayonet {

// What backward needs: every conv's input and output (BN's input), the ReLU outputs, the BN
// statistics, and the multi-scale concatenation at the rays (the full 512-channel map at S/2
// is never built).
struct EncoderCache {
  Tensor input;  // the normalised image, conv1's input [B, 3, S, S]
  Tensor c0;     // conv1's output
  Tensor f0;     // relu(bn1(c0)) [B, widths[0], S/2, S/2]
  BatchNormSaved bn0;
  Buffer<int> pool_indices;  // maxpool's argmax per output
  struct Block {
    Tensor x;       // block input (the previous block's y, or the maxpool output)
    Tensor c1, a1;  // conv1's output and relu(bn1(c1)), conv2's input
    Tensor c2;      // conv2's output
    Tensor down;    // downsample conv's output; empty when the shortcut is the identity
    Tensor y;       // block output, after the final ReLU
    BatchNormSaved bn1, bn2, bn_down;
  };
  std::vector<Block> blocks;  // layer1.0, layer1.1, ..., layer4.1
  Tensor pooled;              // avgpool(f4) [B, widths[3]], fc's input
  Tensor h;                   // fc's output [B, global_dim], fc_global's input
  // encoder_local_at_rays: the concatenated map sampled at the rays [B * T, 512], and the
  // sampling operator of each source (f0, layer1..3).
  Tensor rays_input;
  std::array<SparseSampleIndex, 4> rays_index;
};

// image [B, 3, S, S] with values in [0, 1] (S = config().image_size); the ImageNet
// normalisation happens inside. z must be [B, global_dim], local [B, S/2, S/2, local_dim]
// (channels last, as sample_decoder_input reads it) or empty (the map is then not built:
// encoder_local_at_rays gives C at the rays instead).
// Train mode normalises with batch statistics and updates the running statistics in weights
// (weights.batchnorm("encoder.features.bn1"), "encoder.features.layer1.0.bn1", ...); Eval uses
// them. Fills cache for encoder_local_at_rays and encoder_backward_at_rays. Throws Error on
// mismatched shapes before anything is enqueued.
void encoder_forward(Context& ctx, ModelWeights& weights, const Tensor& image, BatchNormMode mode, Tensor& z,
                     Tensor& local, EncoderCache& cache);

// The parts of the forward that EncoderInference (core/model/encoder_inference) shares:
//   check_encoder_shapes: image [B, 3, S, S] with B >= 1, z [B, global_dim] and local
//     [B, S/2, S/2, local_dim] (when required or given), else Error naming op; returns B;
//   imagenet_normalize: (image - mean) / std per channel;
//   local_map_sources: the maps C comes from, f0 and the outputs of layer1..3, out of f0 and
//     the eight blocks' outputs;
//   global_feature_forward: z = fc_global(fc(avgpool(f4))) (pooled and h are fc's and
//     fc_global's inputs, kept for backward);
//   local_map_forward: C [B, S/2, S/2, local_dim] (channels last) from those sources.
std::int64_t check_encoder_shapes(const char* op, const ModelConfig& cfg, const Tensor& image, const Tensor& z,
                                  const Tensor& local, bool local_required);
Tensor imagenet_normalize(Context& ctx, const Tensor& image);
std::array<Tensor, 4> local_map_sources(const std::vector<Tensor>& block_outputs, const Tensor& f0);
void global_feature_forward(Context& ctx, const ModelWeights& weights, const Tensor& f4, Tensor& pooled, Tensor& h,
                            Tensor& z);
void local_map_forward(Context& ctx, const ModelWeights& weights, const std::array<Tensor, 4>& sources,
                       Tensor& local);

// C sampled at rays without the full map: the bilinear upsampling and the sampling at the rays
// are linear and conv_local is a 1x1 conv, so
//   sample(conv_local(concat(f0, up(f1), up(f2), up(f3))), p) = conv_local(concat(sample(up(f_i), p)))
// and each sample(up(f_i), p) is a short weighted sum of f_i's pixels (core/ops/sparse_sample).
// Training samples 1024 rays of a 12544-pixel map: conv_local runs on 12x fewer rows and the
// 512-channel map is never built. coords: [B, T, 2] (u, v) host values; out [B * T, local_dim],
// before the L2 normalisation. Keeps the sampled rows and operators in the cache.
void encoder_local_at_rays(Context& ctx, const ModelWeights& weights, const std::vector<float>& coords,
                           EncoderCache& cache, Tensor& out);

// From dz [B, global_dim] and dout [B * T, local_dim], the gradient of encoder_local_at_rays'
// out: writes (overwrites) the gradient of every encoder.* parameter into weights.grad(name).
// cache must be from the forward pass and encoder_local_at_rays (weights unchanged since).
// The image gets no gradient.
void encoder_backward_at_rays(Context& ctx, ModelWeights& weights, const EncoderCache& cache, const Tensor& dz,
                              const Tensor& dout);

}  // namespace rayonet

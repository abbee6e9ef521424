#include "core/model/encoder.hpp"

#include <array>
#include <string>
#include <vector>

#include "core/model/layer_ops.hpp"
#include "core/ops/gemm.hpp"
#include "core/ops/conv2d.hpp"
#include "core/ops/nchw_checks.hpp"
#include "core/ops/pointwise.hpp"
#include "core/ops/pool.hpp"
#include "core/ops/sparse_sample.hpp"
#include "core/ops/upsample.hpp"

namespace rayonet {

namespace {

Conv2dParams conv_params(const Conv2dLayer& conv) {
  Conv2dParams p;
  p.stride = conv.stride;
  p.padding = conv.padding();
  return p;
}

// The BatchNorm2d of a bias-free conv of x, then the epilogue's shortcut and ReLU. Keeps the
// conv output (BN's input) and BN's statistics for backward.
Tensor conv_bn_forward(Context& ctx, ModelWeights& w, const ConvBnLayer& layer, const Tensor& x, BatchNormMode mode,
                       Tensor& conv_out, BatchNormSaved& saved, const BatchNormEpilogue& epilogue = {}) {
  const std::string& bn = layer.bn.name;
  conv_out = conv2d_forward(ctx, x, w.tensor(layer.conv.name + ".weight"), nullptr, conv_params(layer.conv));
  Tensor out = Tensor::empty(ctx, conv_out.shape());
  batchnorm2d_forward(ctx, conv_out, &w.tensor(bn + ".weight"), &w.tensor(bn + ".bias"), w.batchnorm(bn), mode, out,
                      saved, epilogue);
  return out;
}

// Backward of conv_bn_forward from dout: writes the gradients of the conv weight and of BN's
// gamma and beta; returns dx, unless need_dx is false (conv1 of the stem: the image gets none).
Tensor conv_bn_backward(Context& ctx, const ModelWeights& w, const ConvBnLayer& layer, const Tensor& x,
                        const Tensor& conv_out, const BatchNormSaved& saved, const Tensor& dout, bool need_dx = true) {
  const std::string& bn = layer.bn.name;
  Tensor dconv = Tensor::empty(ctx, conv_out.shape());
  Tensor dgamma = w.grad(bn + ".weight"), dbeta = w.grad(bn + ".bias");
  batchnorm2d_backward(ctx, dout, conv_out, &w.tensor(bn + ".weight"), saved, dconv, &dgamma, &dbeta);
  const Tensor& weight = w.tensor(layer.conv.name + ".weight");
  const Conv2dParams p = conv_params(layer.conv);
  Tensor dweight = w.grad(layer.conv.name + ".weight");
  conv2d_backward_weights(ctx, x, dconv, p, dweight);
  if (!need_dx) return {};
  return conv2d_backward_data(ctx, dconv, weight, x.shape(), p);
}

// BasicBlock: y = relu(bn2(conv2(relu(bn1(conv1(x))))) + shortcut(x)).
Tensor block_forward(Context& ctx, ModelWeights& w, const EncoderBlock& layer, const Tensor& x, BatchNormMode mode,
                     EncoderCache::Block& c) {
  c.x = x;
  c.a1 = conv_bn_forward(ctx, w, layer.conv1, x, mode, c.c1, c.bn1, {nullptr, true});
  // The shortcut first, so that conv2's BN adds it and applies the ReLU in its own pass.
  const Tensor shortcut =
      layer.downsample ? conv_bn_forward(ctx, w, *layer.downsample, x, mode, c.down, c.bn_down) : x;
  c.y = conv_bn_forward(ctx, w, layer.conv2, c.a1, mode, c.c2, c.bn2, {&shortcut, true});
  return c.y;
}

// The gradient of a block's input in two parts, the main path's and the shortcut's: their sum
// is taken where it is next read (relu_backward_sum, or the stem's add).
struct BlockInputGradient {
  Tensor main, shortcut;
};

// Backward of block_forward from the gradient of its output y, given as the parts y collects:
// the next block's two (or the global branch's one, in main), and the local map's (`source`,
// or null) where y is one of its sources.
BlockInputGradient block_backward(Context& ctx, const ModelWeights& w, const EncoderBlock& layer,
                                  const EncoderCache::Block& c, const BlockInputGradient& dy_parts,
                                  const Tensor* source) {
  // The gradient before the final ReLU, from the parts summed in a fixed order.
  Tensor dy = Tensor::empty(ctx, c.y.shape());
  if (dy_parts.shortcut.empty()) {
    if (source) throw Error("block_backward: a local-map gradient without the next block's");
    relu_backward(ctx, c.y, dy_parts.main, dy);
  } else {
    relu_backward_sum(ctx, c.y, dy_parts.main, dy_parts.shortcut, source, dy);
  }
  Tensor da1 = conv_bn_backward(ctx, w, layer.conv2, c.a1, c.c2, c.bn2, dy);
  relu_backward(ctx, c.a1, da1, da1);
  BlockInputGradient dx;
  dx.main = conv_bn_backward(ctx, w, layer.conv1, c.x, c.c1, c.bn1, da1);
  dx.shortcut = layer.downsample ? conv_bn_backward(ctx, w, *layer.downsample, c.x, c.down, c.bn_down, dy) : dy;
  return dx;
}

// local_map_sources of the cached maps.
std::array<Tensor, 4> local_sources(const EncoderCache& c) {
  std::vector<Tensor> outputs;
  for (const EncoderCache::Block& b : c.blocks) outputs.push_back(b.y);
  return local_map_sources(outputs, c.f0);
}

}  // namespace

// (image - mean) / std per channel, as a 1x1 conv with the diagonal weight 1 / std and the
// bias -mean / std (no elementwise op takes per-channel constants). It cannot be folded into
// conv1: conv1 zero-pads the normalised image, not the raw one.
Tensor imagenet_normalize(Context& ctx, const Tensor& image) {
  constexpr double kMean[3] = {0.485, 0.456, 0.406}, kStd[3] = {0.229, 0.224, 0.225};
  std::vector<float> weight(9, 0.0f), bias(3);
  for (int c = 0; c < 3; ++c) {
    weight[static_cast<std::size_t>(c * 4)] = static_cast<float>(1.0 / kStd[c]);
    bias[static_cast<std::size_t>(c)] = static_cast<float>(-kMean[c] / kStd[c]);
  }
  const Tensor w = Tensor::from_host(ctx, {3, 3, 1, 1}, weight), b = Tensor::from_host(ctx, {3}, bias);
  return conv2d_forward(ctx, image, w, &b, {});
}

std::int64_t check_encoder_shapes(const char* op, const ModelConfig& cfg, const Tensor& image, const Tensor& z,
                                  const Tensor& local, bool local_required) {
  const std::int64_t S = cfg.image_size, B = image.rank() == 4 ? image.dim(0) : 0;
  if (B < 1)
    throw Error(std::string(op) + ": image must be a non-empty [B, 3, S, S], got " + shape_string(image.shape()));
  detail::check_shape(op, "image", image.shape(), {B, 3, S, S});
  detail::check_shape(op, "z", z.shape(), {B, cfg.global_dim});
  if (local_required || !local.empty())
    detail::check_shape(op, "local", local.shape(), {B, S / 2, S / 2, cfg.local_dim});
  return B;
}

std::array<Tensor, 4> local_map_sources(const std::vector<Tensor>& block_outputs, const Tensor& f0) {
  const auto last_of = [&](int stage) { return block_outputs[static_cast<std::size_t>((stage + 1) * kBlocksPerStage - 1)]; };
  return {f0, last_of(0), last_of(1), last_of(2)};
}

void global_feature_forward(Context& ctx, const ModelWeights& weights, const Tensor& f4, Tensor& pooled, Tensor& h,
                            Tensor& z) {
  const NetworkLayers& layers = weights.layers();
  pooled = global_avgpool_forward(ctx, f4);
  h = Tensor::empty(ctx, {f4.dim(0), weights.config().global_dim});
  linear_forward(ctx, weights, layers.fc, pooled, 0.0f, false, h);
  linear_forward(ctx, weights, layers.fc_global, h, 0.0f, false, z);
}

void local_map_forward(Context& ctx, const ModelWeights& weights, const std::array<Tensor, 4>& sources,
                       Tensor& local) {
  // Local feature map: conv_local of the multi-scale concatenation. conv_local (1x1) and the
  // bilinear upsampling are both linear and commute, so each source is projected to
  // local_dim channels at its own resolution and then upsampled and summed:
  //   local = W_0 f0 + b + sum_i up(W_i l_i),  W = [W_0 | W_1 | W_2 | W_3] by input channels.
  // Same result up to rounding, at 0.6 instead of 3.3 GFLOP per 224 px image, and the
  // 512-channel concatenation is never built. The map is channels last: each projection is a
  // product with pixels as rows, [P_i, local_dim] = l_i^T W_i^T (l_i is [C_i, P_i] per image,
  // W_i the columns of W for its channels), the bias in the first one's epilogue; the
  // upsampling and the decoder's sampling then read each pixel's channels contiguously.
  const ModelConfig& cfg = weights.config();
  const std::int64_t B = local.dim(0);
  const LinearLayer conv_local = as_linear(weights.layers().conv_local);
  const Tensor& bias = weights.tensor(conv_local.name + ".bias");
  const Tensor weight = weight_matrix(weights, conv_local);  // [local_dim, 512]
  const std::int64_t L = cfg.local_dim;
  std::vector<Tensor> projected;
  std::int64_t first_channel = 0;  // of W's columns, for source i
  for (std::size_t i = 0; i < sources.size(); ++i) {
    const Tensor& src = sources[i];
    const std::int64_t C = src.dim(1), H = src.dim(2), W = src.dim(3), P = H * W;
    Tensor& out = i == 0 ? local : projected.emplace_back(Tensor::empty(ctx, {B, H, W, L}));
    GemmShape s;
    s.m = P;
    s.n = L;
    s.k = C;
    s.trans_a = Transpose::Yes;
    s.trans_b = Transpose::Yes;
    GemmEpilogue e;
    e.bias = i == 0 ? &bias : nullptr;
    gemm_strided_batched(ctx, s, {&src.buffer(), 0, P}, C * P, {&weight.buffer(), first_channel, weight.dim(1)}, 0,
                         {&out.buffer(), 0, L}, P * L, B, e);
    first_channel += C;
  }
  upsample_bilinear_accumulate(ctx, projected, local);
}

void encoder_forward(Context& ctx, ModelWeights& weights, const Tensor& image, BatchNormMode mode, Tensor& z,
                     Tensor& local, EncoderCache& cache) {
  const char* op = "encoder_forward";
  const ModelConfig& cfg = weights.config();
  const NetworkLayers& layers = weights.layers();
  const std::int64_t S = cfg.image_size, B = check_encoder_shapes(op, cfg, image, z, local, false);
  // layer4 is S/32 square; its batch statistics need more than one value per channel.
  if (mode == BatchNormMode::Train && B * (S / 32) * (S / 32) < 2)
    throw Error("encoder_forward: train mode needs more than one value per channel in layer4 (B = " +
                std::to_string(B) + ", S = " + std::to_string(S) + ")");

  cache = EncoderCache{};
  cache.input = imagenet_normalize(ctx, image);

  // Stem: f0 = relu(bn1(conv1(x))), then the 3x3/2 max pool.
  cache.f0 = conv_bn_forward(ctx, weights, layers.stem, cache.input, mode, cache.c0, cache.bn0, {nullptr, true});
  MaxPool2dResult pool = maxpool2d_forward(ctx, cache.f0);
  cache.pool_indices = pool.indices;

  // layer1..layer4.
  Tensor x = pool.output;
  for (const EncoderBlock& block : layers.encoder_blocks)
    x = block_forward(ctx, weights, block, x, mode, cache.blocks.emplace_back());

  // Global feature: z = fc_global(fc(avgpool(f4))), no activation between.
  global_feature_forward(ctx, weights, x, cache.pooled, cache.h, z);

  if (local.empty()) return;
  local_map_forward(ctx, weights, local_sources(cache), local);
}

namespace {

// The trunk's backward from dz and the gradients of the four local sources (f0, layer1..3).
void trunk_backward(Context& ctx, ModelWeights& weights, const EncoderCache& cache, const Tensor& dz,
                    const std::array<Tensor, 4>& dsources) {
  const NetworkLayers& layers = weights.layers();
  // Global branch, back to the gradient of f4.
  Tensor dh = Tensor::empty(ctx, cache.h.shape()), dpooled = Tensor::empty(ctx, cache.pooled.shape());
  linear_backward(ctx, weights, layers.fc_global, cache.h, dz, 0.0f, dh);
  linear_backward(ctx, weights, layers.fc, cache.pooled, dh, 0.0f, dpooled);
  BlockInputGradient g;
  g.main = global_avgpool_backward(ctx, dpooled, cache.blocks.back().y.shape());

  // layer4..layer1, last block first; the outputs of layer1..3 also feed the local map.
  for (int stage = kEncoderStages - 1; stage >= 0; --stage) {
    for (int block = kBlocksPerStage - 1; block >= 0; --block) {
      const auto i = static_cast<std::size_t>(stage * kBlocksPerStage + block);
      const bool stage_output = block == kBlocksPerStage - 1 && stage < kEncoderStages - 1;
      const Tensor* source = stage_output ? &dsources[static_cast<std::size_t>(stage + 1)] : nullptr;
      g = block_backward(ctx, weights, layers.encoder_blocks[i], cache.blocks[i], g, source);
    }
  }

  // Stem: f0 feeds the max pool and the local map.
  Tensor dpool = Tensor::empty(ctx, g.main.shape());
  add_forward(ctx, g.main, g.shortcut, dpool);
  MaxPoolBackwardEpilogue into_stem;
  into_stem.add = &dsources[0];
  into_stem.relu_output = &cache.f0;
  Tensor df0 = maxpool2d_backward(ctx, dpool, cache.pool_indices, cache.f0.shape(), {}, into_stem);
  conv_bn_backward(ctx, weights, layers.stem, cache.input, cache.c0, cache.bn0, df0, false);
}

void check_backward_cache(const ModelConfig& cfg, const EncoderCache& cache, const Tensor& dz) {
  if (cache.blocks.size() != static_cast<std::size_t>(kEncoderStages * kBlocksPerStage))
    throw Error("encoder_backward_at_rays: the cache is not from a forward pass");
  detail::check_shape("encoder_backward_at_rays", "dz", dz.shape(), {cache.f0.dim(0), cfg.global_dim});
}

}  // namespace

void encoder_local_at_rays(Context& ctx, const ModelWeights& weights, const std::vector<float>& coords,
                           EncoderCache& cache, Tensor& out) {
  const char* op = "encoder_local_at_rays";
  const ModelConfig& cfg = weights.config();
  if (cache.blocks.size() != static_cast<std::size_t>(kEncoderStages * kBlocksPerStage))
    throw Error(std::string(op) + ": the cache is not from a forward pass");
  const std::int64_t B = cache.f0.dim(0), K = cfg.local_concat_channels();
  if (coords.empty() || coords.size() % static_cast<std::size_t>(2 * B) != 0)
    throw Error(std::string(op) + ": " + std::to_string(coords.size()) + " coordinates do not split into " +
                std::to_string(B) + " images of (u, v) pairs");
  const auto T = static_cast<std::int64_t>(coords.size()) / (2 * B);
  detail::check_shape(op, "out", out.shape(), {B * T, cfg.local_dim});
  // Each source sampled at the rays as if upsampled to S/2, into its columns of the concatenation.
  cache.rays_input = Tensor::empty(ctx, {B * T, K});
  const std::array<Tensor, 4> sources = local_sources(cache);
  const std::int64_t H = cache.f0.dim(2), W = cache.f0.dim(3);
  std::int64_t first = 0;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    cache.rays_index[i] = sparse_sample_index(ctx, coords, B, T, sources[i].dim(2), sources[i].dim(3), H, W);
    sparse_sample_forward(ctx, cache.rays_index[i], sources[i], cache.rays_input, first);
    first += sources[i].dim(1);
  }
  linear_forward(ctx, weights, as_linear(weights.layers().conv_local), cache.rays_input, 0.0f, false, out);
}

void encoder_backward_at_rays(Context& ctx, ModelWeights& weights, const EncoderCache& cache, const Tensor& dz,
                              const Tensor& dout) {
  const char* op = "encoder_backward_at_rays";
  const ModelConfig& cfg = weights.config();
  check_backward_cache(cfg, cache, dz);
  const std::int64_t B = cache.f0.dim(0), K = cfg.local_concat_channels();
  if (cache.rays_input.empty() || cache.rays_input.dim(1) != K)
    throw Error(std::string(op) + ": the cache holds no ray samples (run encoder_local_at_rays first)");
  const std::int64_t T = cache.rays_input.dim(0) / B;
  detail::check_shape(op, "dout", dout.shape(), {B * T, cfg.local_dim});

  // conv_local as a linear map on the sampled rows: dW = dout^T X, db = column sums, dX = dout W.
  Tensor drows = Tensor::empty(ctx, {B * T, K});
  linear_backward(ctx, weights, as_linear(weights.layers().conv_local), cache.rays_input, dout, 0.0f, drows);

  // Each source's columns of drows, through the transposed sampling, to the source's gradient.
  const std::array<Tensor, 4> sources = local_sources(cache);
  std::array<Tensor, 4> dsources;
  std::int64_t first = 0;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    dsources[i] = Tensor::empty(ctx, sources[i].shape());
    sparse_sample_backward(ctx, cache.rays_index[i], drows, dsources[i], first);
    first += sources[i].dim(1);
  }
  trunk_backward(ctx, weights, cache, dz, dsources);
}

}  // namespace rayonet

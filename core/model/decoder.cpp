#include "core/model/decoder.hpp"

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "core/model/layer_ops.hpp"
#include "core/ops/cbn.hpp"
#include "core/ops/concat.hpp"
#include "core/ops/nchw_checks.hpp"
#include "core/ops/gemm.hpp"
#include "core/ops/pointwise.hpp"

namespace rayonet {

namespace {

struct Batch {
  std::int64_t images = 0, rays = 0;  // B and R = B * T
};

// B and R of the inputs, checked against the weights' configuration, with the [R, samples]
// logits (forward) or their gradient (backward).
Batch check_inputs(const char* op, const ModelConfig& cfg, const DecoderInputs& in, const char* logits_name,
                   const Tensor& logits) {
  if (in.z.rank() != 2 || in.z.empty())
    throw Error(std::string(op) + ": z must be a non-empty [B, global_dim], got " + shape_string(in.z.shape()));
  if (in.points.rank() != 2 || in.points.empty())
    throw Error(std::string(op) + ": points must be a non-empty [B * T, 2], got " + shape_string(in.points.shape()));
  const Batch b{in.z.dim(0), in.points.dim(0)};
  detail::check_shape(op, "z", in.z.shape(), {b.images, cfg.global_dim});
  detail::check_shape(op, "scale", in.scale.shape(), {b.images});
  detail::check_shape(op, "points", in.points.shape(), {b.rays, 2});
  detail::check_shape(op, "local", in.local.shape(), {b.rays, cfg.local_dim});
  if (b.rays % b.images != 0)
    throw Error(std::string(op) + ": " + std::to_string(b.rays) + " rays do not split into " +
                std::to_string(b.images) + " images");
  detail::check_shape(op, logits_name, logits.shape(), {b.rays, cfg.samples});
  return b;
}

// Rows of width `cols` at the start of a scratch tensor's buffer.
Tensor scratch_view(const Tensor& scratch, std::int64_t rows, std::int64_t cols) {
  return Tensor({rows, cols}, scratch.buffer().slice(0, static_cast<std::size_t>(rows * cols)));
}

// out = relu(CBN(x, c)): gamma = conv_gamma(c) and beta = conv_beta(c), one row per image,
// around the layer's non-affine BatchNorm1d. Every CBN of the decoder is followed by a ReLU,
// so it is always fused.
void cbn_layer_forward(Context& ctx, ModelWeights& w, const CbnLayer& layer, const Tensor& c, const Tensor& x,
                       BatchNormMode mode, Tensor& out, CbnCache& cache) {
  cache.gamma = Tensor::empty(ctx, {c.dim(0), x.dim(1)});
  cache.beta = Tensor::empty(ctx, {c.dim(0), x.dim(1)});
  linear_forward(ctx, w, layer.gamma, c, 0.0f, false, cache.gamma);
  linear_forward(ctx, w, layer.beta, c, 0.0f, false, cache.beta);
  cbn_forward(ctx, x, cache.gamma, cache.beta, w.batchnorm(layer.bn.name), mode, true, out, cache.saved);
}

// Backward of cbn_layer_forward from dout (the gradient of its ReLU output): dx (or dx += it,
// add_to_dx), the gradients of conv_gamma and conv_beta, and dc += the gradient through them
// to c.
void cbn_layer_backward(Context& ctx, const ModelWeights& w, const CbnLayer& layer, const Tensor& c, const Tensor& x,
                        const CbnCache& cache, const Tensor& dout, Tensor& dx, Tensor& dc, bool add_to_dx = false) {
  Tensor dgamma = Tensor::empty(ctx, cache.gamma.shape()), dbeta = Tensor::empty(ctx, cache.beta.shape());
  cbn_backward(ctx, dout, x, cache.gamma, cache.beta, cache.saved, true, dx, dgamma, dbeta, add_to_dx);
  linear_backward(ctx, w, layer.gamma, c, dgamma, 1.0f, dc);
  linear_backward(ctx, w, layer.beta, c, dbeta, 1.0f, dc);
}

}  // namespace

void decoder_forward(Context& ctx, ModelWeights& weights, const DecoderInputs& in, BatchNormMode mode, Tensor& logits,
                     DecoderCache& cache) {
  const char* op = "decoder_forward";
  const ModelConfig& cfg = weights.config();
  const NetworkLayers& layers = weights.layers();
  const Batch batch = check_inputs(op, cfg, in, "logits", logits);
  const std::int64_t B = batch.images, R = batch.rays, H = cfg.hidden_dim;
  if (mode == BatchNormMode::Train && R < 2)
    throw Error("decoder_forward: train mode needs more than one ray for its batch statistics");

  cache = DecoderCache{};
  cache.images = B;
  cache.rays = R;
  cache.condition = Tensor::empty(ctx, {B, cfg.condition_dim()});
  concat_columns_forward(ctx, {in.z, in.scale.view({B, 1})}, cache.condition);
  const Tensor& c = cache.condition;

  // ReLU and CBN outputs go to one scratch buffer: each is consumed by the next product.
  Tensor act = Tensor::empty(ctx, {R, std::max<std::int64_t>(cfg.mixer_in(), H)});

  // Mixer J: x = concat(p, C_p); per block h = fc_0(relu(x)), out = shortcut(x) + fc_1(relu(h)).
  Tensor x = Tensor::empty(ctx, {R, cfg.mixer_in()});
  mixer_input(ctx, in.points, in.local, x);
  for (std::size_t i = 0; i < layers.mixer.size(); ++i) {
    const MixerBlock& layer = layers.mixer[i];
    DecoderCache::MixerBlock& blk = cache.mixer.emplace_back();
    if (i > 0) blk.x = x;  // the first block's input is recomputed from `in` in backward
    Tensor a0 = scratch_view(act, R, x.dim(1));
    relu_forward(ctx, x, a0);
    // Zero blocks are skipped in every product of a ReLU output but the first block's (p and
    // C_p, zeros scattered). Masks of non-GEMM outputs take a pass of nonzero_mask.
    const NonzeroMask a0_mask = i > 0 ? nonzero_mask(ctx, a0) : NonzeroMask{};
    blk.a1 = Tensor::empty(ctx, {R, H});
    blk.a1_mask = NonzeroMask::for_matrix(ctx, R, H);
    linear_forward(ctx, weights, layer.fc_0, a0, 0.0f, true, blk.a1, i > 0 ? &a0_mask : nullptr, &blk.a1_mask);
    Tensor out = Tensor::empty(ctx, {R, H});
    if (layer.shortcut) {
      linear_forward(ctx, weights, *layer.shortcut, x, 0.0f, false, out);
      linear_forward(ctx, weights, layer.fc_1, blk.a1, 1.0f, false, out, &blk.a1_mask);
    } else {
      linear_forward(ctx, weights, layer.fc_1, blk.a1, 0.0f, false, out, &blk.a1_mask);
      add_inplace(ctx, out, x);
    }
    x = out;
  }

  // Decoder D: per block h = fc_0(relu(bn_0(x, c))), out = x + fc_1(relu(bn_1(h, c))).
  Tensor a = scratch_view(act, R, H);
  for (const DecoderBlock& layer : layers.decoder_blocks) {
    DecoderCache::DecoderBlock& blk = cache.blocks.emplace_back();
    blk.x = x;
    cbn_layer_forward(ctx, weights, layer.bn_0, c, x, mode, a, blk.bn_0);
    blk.h = Tensor::empty(ctx, {R, H});
    const NonzeroMask a_mask0 = nonzero_mask(ctx, a);
    linear_forward(ctx, weights, layer.fc_0, a, 0.0f, false, blk.h, &a_mask0);
    cbn_layer_forward(ctx, weights, layer.bn_1, c, blk.h, mode, a, blk.bn_1);
    Tensor out = Tensor::empty(ctx, {R, H});
    const NonzeroMask a_mask1 = nonzero_mask(ctx, a);
    linear_forward(ctx, weights, layer.fc_1, a, 0.0f, false, out, &a_mask1);
    add_inplace(ctx, out, x);
    x = out;
  }

  // Head: fc_out(relu(bn(x, c))).
  cache.head_x = x;
  cbn_layer_forward(ctx, weights, layers.head_bn, c, x, mode, a, cache.head_bn);
  const NonzeroMask head_mask = nonzero_mask(ctx, a);
  linear_forward(ctx, weights, layers.fc_out, a, 0.0f, false, logits, &head_mask);
}

void decoder_backward(Context& ctx, ModelWeights& weights, const DecoderInputs& in, const DecoderCache& cache,
                      const Tensor& dlogits, Tensor& dlocal, Tensor& dz) {
  const char* op = "decoder_backward";
  const ModelConfig& cfg = weights.config();
  const NetworkLayers& layers = weights.layers();
  const Batch batch = check_inputs(op, cfg, in, "dlogits", dlogits);
  const std::int64_t B = batch.images, R = batch.rays, H = cfg.hidden_dim;
  detail::check_shape(op, "dlocal", dlocal.shape(), {R, cfg.local_dim});
  detail::check_shape(op, "dz", dz.shape(), {B, cfg.global_dim});
  if (cache.images != B || cache.rays != R || cache.mixer.size() != layers.mixer.size() ||
      cache.blocks.size() != layers.decoder_blocks.size())
    throw Error("decoder_backward: the cache is not from a forward pass of these inputs (" +
                std::to_string(cache.images) + " images, " + std::to_string(cache.rays) + " rays)");
  const Tensor& c = cache.condition;

  // g is the gradient of the residual stream; a and t are scratch. dc collects the gradient
  // of c from all CBNs, in a fixed order.
  Tensor g = Tensor::empty(ctx, {R, H}), a = Tensor::empty(ctx, {R, H}), t = Tensor::empty(ctx, {R, H});
  Tensor dc = Tensor::zeros(ctx, {B, cfg.condition_dim()});

  // Head. The CBN + ReLU outputs are recomputed (cbn_apply) rather than kept by forward.
  // They feed only the weight gradients, so they are written as those products' op(B) panels.
  constexpr MatrixLayout kPanels = MatrixLayout::GemmPanels;
  cbn_apply(ctx, cache.head_x, cache.head_bn.gamma, cache.head_bn.beta, cache.head_bn.saved, true, a, kPanels);
  linear_backward(ctx, weights, layers.fc_out, a, dlogits, 0.0f, t, nullptr, kPanels);
  cbn_layer_backward(ctx, weights, layers.head_bn, c, cache.head_x, cache.head_bn, t, g, dc);

  // Decoder blocks, last first: out = x + fc_1(relu(bn_1(h))), h = fc_0(relu(bn_0(x))).
  for (std::size_t i = layers.decoder_blocks.size(); i-- > 0;) {
    const DecoderBlock& layer = layers.decoder_blocks[i];
    const DecoderCache::DecoderBlock& blk = cache.blocks[i];
    cbn_apply(ctx, blk.h, blk.bn_1.gamma, blk.bn_1.beta, blk.bn_1.saved, true, a, kPanels);
    linear_backward(ctx, weights, layer.fc_1, a, g, 0.0f, t, nullptr, kPanels);
    cbn_layer_backward(ctx, weights, layer.bn_1, c, blk.h, blk.bn_1, t, a, dc);  // a = dh
    cbn_apply(ctx, blk.x, blk.bn_0.gamma, blk.bn_0.beta, blk.bn_0.saved, true, t, kPanels);
    linear_backward(ctx, weights, layer.fc_0, t, a, 0.0f, t, nullptr, kPanels);
    cbn_layer_backward(ctx, weights, layer.bn_0, c, blk.x, blk.bn_0, t, g, dc, true);  // the residual path adds g
  }

  // Mixer blocks, last first: out = shortcut(x) + fc_1(a1), a1 = relu(fc_0(relu(x))).
  for (std::size_t i = layers.mixer.size(); i-- > 0;) {
    const MixerBlock& layer = layers.mixer[i];
    const DecoderCache::MixerBlock& blk = cache.mixer[i];
    Tensor x = blk.x;
    if (i == 0) {
      x = Tensor::empty(ctx, {R, cfg.mixer_in()});
      mixer_input(ctx, in.points, in.local, x);
    }
    linear_backward(ctx, weights, layer.fc_1, blk.a1, g, 0.0f, t);
    relu_backward(ctx, blk.a1, t, t);
    // dx holds relu(x) for the fc_0 weight gradient, then the gradient of x.
    Tensor dx = x.dim(1) == H ? a : Tensor::empty(ctx, {R, x.dim(1)});
    relu_forward(ctx, x, dx);
    linear_backward(ctx, weights, layer.fc_0, dx, t, 0.0f, dx, &blk.a1_mask);  // t is 0 where a1 is
    relu_backward(ctx, x, dx, dx);
    if (layer.shortcut)
      linear_backward(ctx, weights, *layer.shortcut, x, g, 1.0f, dx);
    else
      add_inplace(ctx, dx, g);
    if (i > 0) {
      std::swap(g, a);  // dx is a: it becomes the stream's gradient
    } else {
      std::vector<Tensor> parts = {Tensor::empty(ctx, {R, 2}), dlocal};  // p gets no gradient
      concat_columns_backward(ctx, dx, parts);
    }
  }

  std::vector<Tensor> parts = {dz, Tensor::empty(ctx, {B, 1})};  // s gets no gradient
  concat_columns_backward(ctx, dc, parts);
}

}  // namespace rayonet

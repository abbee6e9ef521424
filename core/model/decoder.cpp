#include "core/model/decoder.hpp"

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "core/ops/cbn.hpp"
#include "core/ops/concat.hpp"
#include "core/ops/gemm.hpp"
#include "core/ops/pointwise.hpp"
#include "core/ops/reduce.hpp"

namespace rayonet {

namespace {

struct Batch {
  std::int64_t images = 0, rays = 0;  // B and R = B * T
};

void check_shape(const char* op, const char* name, const Tensor& t, const Shape& want) {
  if (t.shape() != want)
    throw Error(std::string(op) + ": " + name + " must be " + shape_string(want) + ", got " + shape_string(t.shape()));
}

// B and R of the inputs, checked against the weights' configuration.
Batch check_inputs(const char* op, const ModelConfig& cfg, const DecoderInputs& in) {
  if (in.z.rank() != 2 || in.z.empty())
    throw Error(std::string(op) + ": z must be a non-empty [B, global_dim], got " + shape_string(in.z.shape()));
  if (in.points.rank() != 2 || in.points.empty())
    throw Error(std::string(op) + ": points must be a non-empty [B * T, 2], got " + shape_string(in.points.shape()));
  const Batch b{in.z.dim(0), in.points.dim(0)};
  check_shape(op, "z", in.z, {b.images, cfg.global_dim});
  check_shape(op, "scale", in.scale, {b.images});
  check_shape(op, "points", in.points, {b.rays, 2});
  check_shape(op, "local", in.local, {b.rays, cfg.local_dim});
  if (b.rays % b.images != 0)
    throw Error(std::string(op) + ": " + std::to_string(b.rays) + " rays do not split into " +
                std::to_string(b.images) + " images");
  return b;
}

// A Linear or kernel-1 Conv1d weight ([out, in] or [out, in, 1]) as the [out, in] matrix.
Tensor matrix(const Tensor& w) { return w.view({w.dim(0), w.numel() / w.dim(0)}); }

// Rows of width `cols` at the start of a scratch tensor's buffer.
Tensor scratch_view(const Tensor& scratch, std::int64_t rows, std::int64_t cols) {
  return Tensor({rows, cols}, scratch.buffer().slice(0, static_cast<std::size_t>(rows * cols)));
}

// y = x W^T [+ b] [+ beta * y], then ReLU when relu: nn.Linear and kernel-1 Conv1d on rows.
// x_mask (x's NonzeroMask) lets the product skip x's zero blocks; y_mask receives y's.
void linear(Context& ctx, const ModelWeights& w, const std::string& name, bool bias, const Tensor& x, float beta,
            bool relu, Tensor& y, const NonzeroMask* x_mask = nullptr, NonzeroMask* y_mask = nullptr) {
  GemmEpilogue e;
  e.bias = bias ? &w.tensor(name + ".bias") : nullptr;
  e.relu = relu;
  e.mask = y_mask;
  gemm(ctx, Transpose::No, Transpose::Yes, 1.0f, x, matrix(w.tensor(name + ".weight")), beta, y, e, x_mask);
}

// Column sums of dy [rows, C] (bias gradients) in channel_sums' fixed order; its second
// output, the sums of squares, is not needed.
void column_sums(Context& ctx, const Tensor& dy, Tensor& sums) {
  const std::int64_t C = dy.dim(1);
  Tensor zero = Tensor::zeros(ctx, {C}), unused = Tensor::empty(ctx, {C});
  channel_sums(ctx, dy, dy, zero, rows_layout(dy), sums, unused);
}

// Backward of linear() without its ReLU: writes dW = dy^T x and db = column sums of dy into
// the gradients, then dx = dy W + dx_beta * dx. dx is written last, so it may share x's
// buffer (the in-order queue runs the dW product first). dy_mask: a NonzeroMask that covers
// dy's nonzeros (the forward ReLU output's, for the gradient behind that ReLU).
void linear_backward(Context& ctx, const ModelWeights& w, const std::string& name, bool bias, const Tensor& x,
                     const Tensor& dy, float dx_beta, Tensor& dx, const NonzeroMask* dy_mask = nullptr) {
  Tensor dweight = matrix(w.grad(name + ".weight"));
  gemm(ctx, Transpose::Yes, Transpose::No, 1.0f, dy, x, 0.0f, dweight);
  if (bias) {
    Tensor dbias = w.grad(name + ".bias");
    column_sums(ctx, dy, dbias);
  }
  gemm(ctx, Transpose::No, Transpose::No, 1.0f, dy, matrix(w.tensor(name + ".weight")), dx_beta, dx, {}, dy_mask);
}

// out = relu(CBN(x, c)) for the CBatchNorm1d `name`: gamma = conv_gamma(c) and
// beta = conv_beta(c), one row per image, around the layer's non-affine BatchNorm1d. Every
// CBN of the decoder is followed by a ReLU, so it is always fused.
void cbn_layer_forward(Context& ctx, ModelWeights& w, const std::string& name, const Tensor& c, const Tensor& x,
                       BatchNormMode mode, Tensor& out, CbnCache& cache) {
  cache.gamma = Tensor::empty(ctx, {c.dim(0), x.dim(1)});
  cache.beta = Tensor::empty(ctx, {c.dim(0), x.dim(1)});
  linear(ctx, w, name + ".conv_gamma", true, c, 0.0f, false, cache.gamma);
  linear(ctx, w, name + ".conv_beta", true, c, 0.0f, false, cache.beta);
  cbn_forward(ctx, x, cache.gamma, cache.beta, w.batchnorm(name + ".bn"), mode, true, out, cache.saved);
}

// Backward of cbn_layer_forward from dout (the gradient of its ReLU output): dx, the
// gradients of conv_gamma and conv_beta, and dc += the gradient through them to c.
void cbn_layer_backward(Context& ctx, const ModelWeights& w, const std::string& name, const Tensor& c,
                        const Tensor& x, const CbnCache& cache, const Tensor& dout, Tensor& dx, Tensor& dc) {
  Tensor dgamma = Tensor::empty(ctx, cache.gamma.shape()), dbeta = Tensor::empty(ctx, cache.beta.shape());
  cbn_backward(ctx, dout, x, cache.gamma, cache.beta, cache.saved, true, dx, dgamma, dbeta);
  linear_backward(ctx, w, name + ".conv_gamma", true, c, dgamma, 1.0f, dc);
  linear_backward(ctx, w, name + ".conv_beta", true, c, dbeta, 1.0f, dc);
}

std::string mixer_name(int i) { return "decoder.fc_geo" + std::to_string(i + 1); }
std::string block_name(int i) { return "decoder.block" + std::to_string(i); }

}  // namespace

void decoder_forward(Context& ctx, ModelWeights& weights, const DecoderInputs& in, BatchNormMode mode, Tensor& logits,
                     DecoderCache& cache) {
  const char* op = "decoder_forward";
  const ModelConfig& cfg = weights.config();
  const Batch batch = check_inputs(op, cfg, in);
  const std::int64_t B = batch.images, R = batch.rays, H = cfg.hidden_dim;
  check_shape(op, "logits", logits, {R, cfg.samples});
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
  concat_columns_forward(ctx, {in.points, in.local}, x);
  for (int i = 0; i < cfg.mixer_blocks; ++i) {
    const std::string name = mixer_name(i);
    DecoderCache::MixerBlock& blk = cache.mixer.emplace_back();
    if (i > 0) blk.x = x;  // the first block's input is recomputed from `in` in backward
    Tensor a0 = scratch_view(act, R, x.dim(1));
    relu_forward(ctx, x, a0);
    // Zero blocks are skipped in every product of a ReLU output but the first block's (p and
    // C_p, zeros scattered). Masks of non-GEMM outputs take a pass of nonzero_mask.
    const NonzeroMask a0_mask = i > 0 ? nonzero_mask(ctx, a0) : NonzeroMask{};
    blk.a1 = Tensor::empty(ctx, {R, H});
    blk.a1_mask = NonzeroMask::for_matrix(ctx, R, H);
    linear(ctx, weights, name + ".fc_0", true, a0, 0.0f, true, blk.a1, i > 0 ? &a0_mask : nullptr, &blk.a1_mask);
    Tensor out = Tensor::empty(ctx, {R, H});
    if (x.dim(1) != H) {
      linear(ctx, weights, name + ".shortcut", false, x, 0.0f, false, out);
      linear(ctx, weights, name + ".fc_1", true, blk.a1, 1.0f, false, out, &blk.a1_mask);
    } else {
      linear(ctx, weights, name + ".fc_1", true, blk.a1, 0.0f, false, out, &blk.a1_mask);
      add_inplace(ctx, out, x);
    }
    x = out;
  }

  // Decoder D: per block h = fc_0(relu(bn_0(x, c))), out = x + fc_1(relu(bn_1(h, c))).
  Tensor a = scratch_view(act, R, H);
  for (int i = 0; i < cfg.decoder_blocks; ++i) {
    const std::string name = block_name(i);
    DecoderCache::DecoderBlock& blk = cache.blocks.emplace_back();
    blk.x = x;
    cbn_layer_forward(ctx, weights, name + ".bn_0", c, x, mode, a, blk.bn_0);
    blk.h = Tensor::empty(ctx, {R, H});
    const NonzeroMask a_mask0 = nonzero_mask(ctx, a);
    linear(ctx, weights, name + ".fc_0", true, a, 0.0f, false, blk.h, &a_mask0);
    cbn_layer_forward(ctx, weights, name + ".bn_1", c, blk.h, mode, a, blk.bn_1);
    Tensor out = Tensor::empty(ctx, {R, H});
    const NonzeroMask a_mask1 = nonzero_mask(ctx, a);
    linear(ctx, weights, name + ".fc_1", true, a, 0.0f, false, out, &a_mask1);
    add_inplace(ctx, out, x);
    x = out;
  }

  // Head: fc_out(relu(bn(x, c))).
  cache.head_x = x;
  cbn_layer_forward(ctx, weights, "decoder.bn", c, x, mode, a, cache.head_bn);
  const NonzeroMask head_mask = nonzero_mask(ctx, a);
  linear(ctx, weights, "decoder.fc_out", true, a, 0.0f, false, logits, &head_mask);
}

void decoder_backward(Context& ctx, ModelWeights& weights, const DecoderInputs& in, const DecoderCache& cache,
                      const Tensor& dlogits, Tensor& dlocal, Tensor& dz) {
  const char* op = "decoder_backward";
  const ModelConfig& cfg = weights.config();
  const Batch batch = check_inputs(op, cfg, in);
  const std::int64_t B = batch.images, R = batch.rays, H = cfg.hidden_dim;
  check_shape(op, "dlogits", dlogits, {R, cfg.samples});
  check_shape(op, "dlocal", dlocal, {R, cfg.local_dim});
  check_shape(op, "dz", dz, {B, cfg.global_dim});
  if (cache.images != B || cache.rays != R || static_cast<int>(cache.mixer.size()) != cfg.mixer_blocks ||
      static_cast<int>(cache.blocks.size()) != cfg.decoder_blocks)
    throw Error("decoder_backward: the cache is not from a forward pass of these inputs (" +
                std::to_string(cache.images) + " images, " + std::to_string(cache.rays) + " rays)");
  const Tensor& c = cache.condition;

  // g is the gradient of the residual stream; a and t are scratch. dc collects the gradient
  // of c from all CBNs, in a fixed order.
  Tensor g = Tensor::empty(ctx, {R, H}), a = Tensor::empty(ctx, {R, H}), t = Tensor::empty(ctx, {R, H});
  Tensor dc = Tensor::zeros(ctx, {B, cfg.condition_dim()});

  // Head. The CBN + ReLU outputs are recomputed (cbn_apply) rather than kept by forward.
  cbn_apply(ctx, cache.head_x, cache.head_bn.gamma, cache.head_bn.beta, cache.head_bn.saved, true, a);
  linear_backward(ctx, weights, "decoder.fc_out", true, a, dlogits, 0.0f, t);
  cbn_layer_backward(ctx, weights, "decoder.bn", c, cache.head_x, cache.head_bn, t, g, dc);

  // Decoder blocks, last first: out = x + fc_1(relu(bn_1(h))), h = fc_0(relu(bn_0(x))).
  for (int i = cfg.decoder_blocks - 1; i >= 0; --i) {
    const std::string name = block_name(i);
    const DecoderCache::DecoderBlock& blk = cache.blocks[static_cast<std::size_t>(i)];
    cbn_apply(ctx, blk.h, blk.bn_1.gamma, blk.bn_1.beta, blk.bn_1.saved, true, a);
    linear_backward(ctx, weights, name + ".fc_1", true, a, g, 0.0f, t);
    cbn_layer_backward(ctx, weights, name + ".bn_1", c, blk.h, blk.bn_1, t, a, dc);  // a = dh
    cbn_apply(ctx, blk.x, blk.bn_0.gamma, blk.bn_0.beta, blk.bn_0.saved, true, t);
    linear_backward(ctx, weights, name + ".fc_0", true, t, a, 0.0f, t);
    cbn_layer_backward(ctx, weights, name + ".bn_0", c, blk.x, blk.bn_0, t, a, dc);
    add_inplace(ctx, g, a);  // the residual path adds g itself
  }

  // Mixer blocks, last first: out = shortcut(x) + fc_1(a1), a1 = relu(fc_0(relu(x))).
  for (int i = cfg.mixer_blocks - 1; i >= 0; --i) {
    const std::string name = mixer_name(i);
    const DecoderCache::MixerBlock& blk = cache.mixer[static_cast<std::size_t>(i)];
    Tensor x = blk.x;
    if (i == 0) {
      x = Tensor::empty(ctx, {R, cfg.mixer_in()});
      concat_columns_forward(ctx, {in.points, in.local}, x);
    }
    const std::int64_t width = x.dim(1);
    linear_backward(ctx, weights, name + ".fc_1", true, blk.a1, g, 0.0f, t);
    relu_backward(ctx, blk.a1, t, t);
    // dx holds relu(x) for the fc_0 weight gradient, then the gradient of x.
    Tensor dx = width == H ? a : Tensor::empty(ctx, {R, width});
    relu_forward(ctx, x, dx);
    linear_backward(ctx, weights, name + ".fc_0", true, dx, t, 0.0f, dx, &blk.a1_mask);  // t is 0 where a1 is
    relu_backward(ctx, x, dx, dx);
    if (width != H)
      linear_backward(ctx, weights, name + ".shortcut", false, x, g, 1.0f, dx);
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

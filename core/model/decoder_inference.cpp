#include "core/model/decoder_inference.hpp"

#include <algorithm>
#include <cmath>

#include "core/model/layer_ops.hpp"
#include "core/ops/pointwise.hpp"
#include "core/ops/sample.hpp"

namespace rayonet {

namespace {

void check_rows(const char* what, const Tensor& t, std::int64_t rows, std::int64_t cols) {
  if (t.rank() != 2 || t.dim(0) != rows || t.dim(1) != cols)
    throw Error(std::string("decoder inference: ") + what + " must be [" + std::to_string(rows) + ", " +
                std::to_string(cols) + "], got " + shape_string(t.shape()));
}

}  // namespace

DecoderInference::DecoderInference(Context& ctx, ModelWeights& weights) : ctx_(ctx), weights_(weights) {
  const ModelConfig& cfg = weights.config();
  const NetworkLayers& layers = weights.layers();
  // The training decoder's weight matrices (weight_matrix), packed once.
  const auto add = [&](const LinearLayer& layer) {
    Linear l;
    l.weight = gemm_pack_b(ctx, Transpose::Yes, weight_matrix(weights, layer));
    l.bias = layer.bias ? &weights.tensor(layer.name + ".bias") : nullptr;
    layers_.emplace(layer.name, std::move(l));
  };
  for (const MixerBlock& block : layers.mixer) {
    add(block.fc_0);
    add(block.fc_1);
    if (block.shortcut) add(*block.shortcut);
  }
  for (const DecoderBlock& block : layers.decoder_blocks) {
    add(block.fc_0);
    add(block.fc_1);
  }
  add(layers.fc_out);
  // What set_condition folds, copied once.
  const auto keep = [&](const std::string& name) {
    const std::vector<float> v = weights.tensor(name).to_host(ctx);
    host_[name] = std::vector<double>(v.begin(), v.end());
  };
  for (const CbnLayer* cbn : cbn_layers(layers)) {
    for (const LinearLayer* l : {&cbn->gamma, &cbn->beta}) {
      keep(l->name + ".weight");
      keep(l->name + ".bias");
    }
    keep(cbn->bn.name + ".running_mean");
    keep(cbn->bn.name + ".running_var");
  }
  for (const DecoderBlock& block : layers.decoder_blocks) keep(block.fc_0.name + ".bias");
  const std::int64_t H = cfg.hidden_dim;
  identity_relu_ = {Tensor::from_host(ctx, {H}, std::vector<float>(static_cast<std::size_t>(H), 1.0f)),
                    Tensor::zeros(ctx, {H})};
}

const DecoderInference::Linear& DecoderInference::layer(const std::string& name) const { return layers_.at(name); }

void DecoderInference::set_condition(const Tensor& z, float scale) {
  const ModelConfig& cfg = weights_.config();
  check_rows("z", z, 1, cfg.global_dim);
  std::vector<double> c;
  for (float v : z.to_host(ctx_)) c.push_back(v);
  c.push_back(scale);
  const std::size_t H = static_cast<std::size_t>(cfg.hidden_dim), Cd = c.size();

  // gamma = conv_gamma(c), beta = conv_beta(c), then relu(gamma * (x - mean) * inv_std + beta)
  // = relu(a * x + b) with a = gamma * inv_std and b = beta - mean * a; in double.
  const auto host = [&](const std::string& name) -> const std::vector<double>& { return host_.at(name); };
  const auto conv = [&](const LinearLayer& layer) {
    const std::vector<double>&w = host(layer.name + ".weight"), &b = host(layer.name + ".bias");
    std::vector<double> out(H);
    for (std::size_t o = 0; o < H; ++o) {
      // Four partial sums: one chain would wait on each add's latency.
      double acc[4] = {b[o], 0.0, 0.0, 0.0};
      const double* row = &w[o * Cd];
      std::size_t k = 0;
      for (; k + 4 <= Cd; k += 4)
        for (std::size_t j = 0; j < 4; ++j) acc[j] += row[k + j] * c[k + j];
      for (; k < Cd; ++k) acc[0] += row[k] * c[k];
      out[o] = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    }
    return out;
  };
  // Every per-column vector of this image goes up in one write: AffineRelu scale and shift
  // per CBN, then fc_0's folded bias per decoder block, each a slice of folded_.
  const std::vector<const CbnLayer*> cbns = cbn_layers(weights_.layers());
  const std::size_t vectors = 2 * cbns.size() + weights_.layers().decoder_blocks.size();
  if (folded_.empty()) folded_ = Tensor::empty(ctx_, {static_cast<std::int64_t>(vectors), cfg.hidden_dim});
  std::vector<float> folded(vectors * H);
  std::size_t next = 0;
  const auto slot = [&](const std::vector<double>& v) {
    std::copy(v.begin(), v.end(), folded.begin() + static_cast<std::ptrdiff_t>(next * H));
    return Tensor({cfg.hidden_dim}, folded_.buffer().slice(next++ * H, H));
  };
  std::map<std::string, std::vector<double>> a_of, b_of;
  cbn_.clear();
  for (const CbnLayer* cbn : cbns) {
    const std::vector<double> gamma = conv(cbn->gamma), beta = conv(cbn->beta);
    const BatchNormState& bn = weights_.batchnorm(cbn->bn.name);
    const std::vector<double>&mean = host(cbn->bn.name + ".running_mean"), &var = host(cbn->bn.name + ".running_var");
    std::vector<double>& a = a_of[cbn->name];
    std::vector<double>& b = b_of[cbn->name];
    a.resize(H);
    b.resize(H);
    for (std::size_t j = 0; j < H; ++j) {
      a[j] = gamma[j] / std::sqrt(var[j] + static_cast<double>(bn.eps));
      b[j] = beta[j] - mean[j] * a[j];
    }
    Tensor a_slot = slot(a);
    cbn_[cbn->name] = {a_slot, slot(b)};
  }
  // fc_0 followed by bn_1 + ReLU: relu(a * (x W^T + bias) + b) = relu(a * (x W^T) + (a * bias + b)).
  fc0_scale_.clear();
  fc0_bias_.clear();
  for (const DecoderBlock& block : weights_.layers().decoder_blocks) {
    const std::vector<double>&bias = host(block.fc_0.name + ".bias"), &a = a_of[block.bn_1.name],
                               &b = b_of[block.bn_1.name];
    std::vector<double> bias_folded(H);
    for (std::size_t j = 0; j < H; ++j) bias_folded[j] = a[j] * bias[j] + b[j];
    fc0_scale_[block.name] = cbn_[block.bn_1.name].scale;
    fc0_bias_[block.name] = slot(bias_folded);
  }
  ctx_.write(folded_.buffer(), folded.data());
  have_condition_ = true;
}

const DecoderInference::AffineRelu& DecoderInference::next_activation(int mixer, int block) const {
  const NetworkLayers& layers = weights_.layers();
  if (mixer >= 0 && mixer + 1 < static_cast<int>(layers.mixer.size())) return identity_relu_;
  const auto next = static_cast<std::size_t>(mixer >= 0 ? 0 : block + 1);
  return cbn_.at(next < layers.decoder_blocks.size() ? layers.decoder_blocks[next].bn_0.name : layers.head_bn.name);
}

void DecoderInference::ensure_scratch(std::int64_t rays) {
  if (rays <= scratch_rays_) return;
  const ModelConfig& cfg = weights_.config();
  const std::int64_t H = cfg.hidden_dim;
  x0_ = Tensor::empty(ctx_, {rays, cfg.mixer_in()});
  x_ = Tensor::empty(ctx_, {rays, H});
  a_ = Tensor::empty(ctx_, {rays, std::max<std::int64_t>(cfg.mixer_in(), H)});
  t_ = Tensor::empty(ctx_, {rays, H});
  scratch_rays_ = rays;
}

std::int64_t DecoderInference::check_run(const Tensor& points, const Tensor& out) {
  if (!have_condition_) throw Error("decoder inference: set_condition must come before run");
  if (points.rank() != 2 || points.dim(0) < 1)
    throw Error("decoder inference: points must be a non-empty [R, 2], got " + shape_string(points.shape()));
  const std::int64_t R = points.dim(0);
  check_rows("points", points, R, 2);
  check_rows("out", out, R, weights_.config().samples);
  ensure_scratch(R);
  return R;
}

Tensor DecoderInference::rows(const Tensor& scratch, std::int64_t r, std::int64_t cols) {
  return Tensor({r, cols}, scratch.buffer().slice(0, static_cast<std::size_t>(r * cols)));
}

void DecoderInference::run(const Tensor& points, const Tensor& local, Tensor& out, Output what) {
  const std::int64_t R = check_run(points, out), in = weights_.config().mixer_in();
  check_rows("local", local, R, weights_.config().local_dim);
  Tensor x0 = rows(x0_, R, in), a0 = rows(a_, R, in);
  mixer_input(ctx_, points, local, x0);
  relu_forward(ctx_, x0, a0);
  run_rows(x0, a0, out, what);
}

void DecoderInference::run_at_points(const Tensor& points, const Tensor& local_map, Tensor& out, Output what) {
  const std::int64_t R = check_run(points, out), in = weights_.config().mixer_in();
  Tensor x0 = rows(x0_, R, in), a0 = rows(a_, R, in);
  sample_decoder_input(ctx_, local_map, points.view({1, R, 2}), x0, a0);  // checks the map's shape
  run_rows(x0, a0, out, what);
}

void DecoderInference::run_rows(const Tensor& x0, const Tensor& a0, Tensor& out, Output what) {
  const ModelConfig& cfg = weights_.config();
  const std::int64_t R = x0.dim(0), H = cfg.hidden_dim;
  Tensor x = rows(x_, R, H), t = rows(t_, R, H), a = rows(a_, R, H);

  // The ReLU outputs come with their NonzeroMask (from the epilogue of the GEMM that writes
  // them, or a nonzero_mask pass), so the products that read them skip the blocks of zeros.
  NonzeroMask t_mask = skip_zeros_ ? NonzeroMask::for_matrix(ctx_, R, H) : NonzeroMask{};
  NonzeroMask a_mask = skip_zeros_ ? NonzeroMask::for_matrix(ctx_, R, H) : NonzeroMask{};
  const auto mask = [&](NonzeroMask& m) { return skip_zeros_ ? &m : nullptr; };
  const auto count = [&](const Tensor& in, const PackedB& w, const NonzeroMask* in_mask) {
    if (!counts_) return;
    const double dense = 2.0 * static_cast<double>(in.dim(0)) * static_cast<double>(w.k) * static_cast<double>(w.n);
    counts_->dense_flops += dense;
    counts_->done_flops += in_mask ? dense * in_mask->set_fraction(ctx_) : dense;
  };

  // y = act(scale * (in W^T) + bias [+ y]) with the next activation's relu(a * y + b) into `next`.
  const auto product = [&](const std::string& name, const Tensor& in, const NonzeroMask* in_mask, Tensor& y,
                           bool accumulate, bool relu, const Tensor* scale, const Tensor* bias,
                           const AffineRelu* next, Tensor* next_out, NonzeroMask* out_mask) {
    const Linear& l = layer(name);
    GemmEpilogue e;
    e.scale = scale;
    e.bias = bias ? bias : l.bias;
    e.relu = relu;
    if (next) {
      e.out2 = next_out;
      e.out2_scale = &next->scale;
      e.out2_shift = &next->shift;
    }
    e.mask = out_mask;
    gemm(ctx_, Transpose::No, 1.0f, in, l.weight, accumulate ? 1.0f : 0.0f, y, e, in_mask);
    count(in, l.weight, in_mask);
  };

  // Mixer J: x = concat(p, C_p); per block h = fc_0(relu(x)), x = shortcut(x) + fc_1(relu(h)).
  const NetworkLayers& layers = weights_.layers();
  // Neighbouring rays sample C nearby, so relu(C_p) shares its zeros too.
  const NonzeroMask a0_mask = skip_zeros_ ? nonzero_mask(ctx_, a0) : NonzeroMask{};
  for (std::size_t i = 0; i < layers.mixer.size(); ++i) {
    const MixerBlock& block = layers.mixer[i];
    const Tensor& in_act = i == 0 ? a0 : a;
    const NonzeroMask* in_mask = !skip_zeros_ ? nullptr : i == 0 ? &a0_mask : &a_mask;
    product(block.fc_0.name, in_act, in_mask, t, false, true, nullptr, nullptr, nullptr, nullptr, mask(t_mask));
    if (i == 0) {
      if (block.shortcut)
        product(block.shortcut->name, x0, nullptr, x, false, false, nullptr, nullptr, nullptr, nullptr, nullptr);
      else
        x = x0;  // same width: the stream starts as the input itself
    }
    product(block.fc_1.name, t, mask(t_mask), x, true, false, nullptr, nullptr,
            &next_activation(static_cast<int>(i), -1), &a, mask(a_mask));
  }

  // Decoder D: per block t = relu(bn_1(fc_0(a))), x += fc_1(t); a = relu(next CBN(x)).
  for (std::size_t i = 0; i < layers.decoder_blocks.size(); ++i) {
    const DecoderBlock& block = layers.decoder_blocks[i];
    product(block.fc_0.name, a, mask(a_mask), t, false, true, &fc0_scale_.at(block.name), &fc0_bias_.at(block.name),
            nullptr, nullptr, mask(t_mask));
    product(block.fc_1.name, t, mask(t_mask), x, true, false, nullptr, nullptr,
            &next_activation(-1, static_cast<int>(i)), &a, mask(a_mask));
  }
  const Linear& head = layer(layers.fc_out.name);
  GemmEpilogue e;
  e.bias = head.bias;
  e.sigmoid = what == Output::Probabilities;
  gemm(ctx_, Transpose::No, 1.0f, a, head.weight, 0.0f, out, e, mask(a_mask));
  count(a, head.weight, mask(a_mask));
}

}  // namespace rayonet

#include "core/model/decoder_inference.hpp"

#include <algorithm>
#include <cmath>

#include "core/ops/concat.hpp"
#include "core/ops/pointwise.hpp"

namespace rayonet {

namespace {

std::string mixer_name(int i) { return "decoder.fc_geo" + std::to_string(i + 1); }
std::string block_name(int i) { return "decoder.block" + std::to_string(i); }

// The CBNs in the order the stream meets them.
std::vector<std::string> cbn_names(const ModelConfig& cfg) {
  std::vector<std::string> names;
  for (int i = 0; i < cfg.decoder_blocks; ++i) {
    names.push_back(block_name(i) + ".bn_0");
    names.push_back(block_name(i) + ".bn_1");
  }
  names.push_back("decoder.bn");
  return names;
}

// The kernel-1 Conv1d / Linear weight as an [out, in] matrix.
Tensor matrix(const Tensor& w) { return w.view({w.dim(0), w.numel() / w.dim(0)}); }

void check_rows(const char* what, const Tensor& t, std::int64_t rows, std::int64_t cols) {
  if (t.rank() != 2 || t.dim(0) != rows || t.dim(1) != cols)
    throw Error(std::string("decoder inference: ") + what + " must be [" + std::to_string(rows) + ", " +
                std::to_string(cols) + "], got " + shape_string(t.shape()));
}

}  // namespace

DecoderInference::DecoderInference(Context& ctx, ModelWeights& weights, bool skip_zeros)
    : ctx_(ctx), weights_(weights), skip_zeros_(skip_zeros) {
  const ModelConfig& cfg = weights.config();
  const auto add = [&](const std::string& name, bool bias) {
    Linear l;
    l.weight = gemm_pack_b(ctx, Transpose::Yes, matrix(weights.tensor(name + ".weight")));
    l.bias = bias ? &weights.tensor(name + ".bias") : nullptr;
    layers_.emplace(name, std::move(l));
  };
  for (int i = 0; i < cfg.mixer_blocks; ++i) {
    const std::string name = mixer_name(i);
    add(name + ".fc_0", true);
    add(name + ".fc_1", true);
    if ((i == 0 ? cfg.mixer_in() : cfg.hidden_dim) != cfg.hidden_dim) add(name + ".shortcut", false);
  }
  for (int i = 0; i < cfg.decoder_blocks; ++i) {
    add(block_name(i) + ".fc_0", true);
    add(block_name(i) + ".fc_1", true);
  }
  add("decoder.fc_out", true);
  // What set_condition folds, copied once.
  const auto keep = [&](const std::string& name) {
    const std::vector<float> v = weights.tensor(name).to_host(ctx);
    host_[name] = std::vector<double>(v.begin(), v.end());
  };
  for (const std::string& name : cbn_names(cfg)) {
    for (const char* part : {".conv_gamma.weight", ".conv_gamma.bias", ".conv_beta.weight", ".conv_beta.bias",
                             ".bn.running_mean", ".bn.running_var"})
      keep(name + part);
  }
  for (int i = 0; i < cfg.decoder_blocks; ++i) keep(block_name(i) + ".fc_0.bias");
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
  const auto conv = [&](const std::string& name) {
    const std::vector<double>&w = host(name + ".weight"), &b = host(name + ".bias");
    std::vector<double> out(H);
    for (std::size_t o = 0; o < H; ++o) {
      double acc = b[o];
      for (std::size_t k = 0; k < Cd; ++k) acc += w[o * Cd + k] * c[k];
      out[o] = acc;
    }
    return out;
  };
  std::map<std::string, std::vector<double>> a_of, b_of;
  cbn_.clear();
  for (const std::string& name : cbn_names(cfg)) {
    const std::vector<double> gamma = conv(name + ".conv_gamma"), beta = conv(name + ".conv_beta");
    const BatchNormState& bn = weights_.batchnorm(name + ".bn");
    const std::vector<double>&mean = host(name + ".bn.running_mean"), &var = host(name + ".bn.running_var");
    std::vector<double>& a = a_of[name];
    std::vector<double>& b = b_of[name];
    a.resize(H);
    b.resize(H);
    for (std::size_t j = 0; j < H; ++j) {
      a[j] = gamma[j] / std::sqrt(var[j] + static_cast<double>(bn.eps));
      b[j] = beta[j] - mean[j] * a[j];
    }
    const std::vector<float> af(a.begin(), a.end()), bf(b.begin(), b.end());
    cbn_[name] = {Tensor::from_host(ctx_, {cfg.hidden_dim}, af), Tensor::from_host(ctx_, {cfg.hidden_dim}, bf)};
  }
  // fc_0 followed by bn_1 + ReLU: relu(a * (x W^T + bias) + b) = relu(a * (x W^T) + (a * bias + b)).
  fc0_scale_.clear();
  fc0_bias_.clear();
  for (int i = 0; i < cfg.decoder_blocks; ++i) {
    const std::string name = block_name(i);
    const std::vector<double>&bias = host(name + ".fc_0.bias"), &a = a_of[name + ".bn_1"], &b = b_of[name + ".bn_1"];
    std::vector<float> folded(H);
    for (std::size_t j = 0; j < H; ++j) folded[j] = static_cast<float>(a[j] * bias[j] + b[j]);
    fc0_scale_[name] = cbn_[name + ".bn_1"].scale;
    fc0_bias_[name] = Tensor::from_host(ctx_, {cfg.hidden_dim}, folded);
  }
  have_condition_ = true;
}

const DecoderInference::AffineRelu& DecoderInference::next_activation(int mixer, int block) const {
  const ModelConfig& cfg = weights_.config();
  if (mixer >= 0 && mixer + 1 < cfg.mixer_blocks) return identity_relu_;
  const int next = mixer >= 0 ? 0 : block + 1;
  return cbn_.at(next < cfg.decoder_blocks ? block_name(next) + ".bn_0" : "decoder.bn");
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

void DecoderInference::run(const Tensor& points, const Tensor& local, Tensor& out, Output what) {
  if (!have_condition_) throw Error("decoder inference: set_condition must come before run");
  const ModelConfig& cfg = weights_.config();
  if (points.rank() != 2 || points.dim(0) < 1)
    throw Error("decoder inference: points must be a non-empty [R, 2], got " + shape_string(points.shape()));
  const std::int64_t R = points.dim(0), H = cfg.hidden_dim;
  check_rows("points", points, R, 2);
  check_rows("local", local, R, cfg.local_dim);
  check_rows("out", out, R, cfg.samples);
  ensure_scratch(R);
  const auto rows = [R](const Tensor& t, std::int64_t cols) {
    return Tensor({R, cols}, t.buffer().slice(0, static_cast<std::size_t>(R * cols)));
  };
  Tensor x0 = rows(x0_, cfg.mixer_in()), x = rows(x_, H), t = rows(t_, H), a = rows(a_, H);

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
  concat_columns_forward(ctx_, {points, local}, x0);
  Tensor a0 = rows(a_, cfg.mixer_in());
  relu_forward(ctx_, x0, a0);
  // Neighbouring rays sample C nearby, so relu(C_p) shares its zeros too.
  const NonzeroMask a0_mask = skip_zeros_ ? nonzero_mask(ctx_, a0) : NonzeroMask{};
  for (int i = 0; i < cfg.mixer_blocks; ++i) {
    const std::string name = mixer_name(i);
    const Tensor& in_act = i == 0 ? a0 : a;
    const NonzeroMask* in_mask = !skip_zeros_ ? nullptr : i == 0 ? &a0_mask : &a_mask;
    product(name + ".fc_0", in_act, in_mask, t, false, true, nullptr, nullptr, nullptr, nullptr, mask(t_mask));
    if (i == 0) {
      if (cfg.mixer_in() != H)
        product(name + ".shortcut", x0, nullptr, x, false, false, nullptr, nullptr, nullptr, nullptr, nullptr);
      else
        x = x0;  // same width: the stream starts as the input itself
    }
    product(name + ".fc_1", t, mask(t_mask), x, true, false, nullptr, nullptr, &next_activation(i, -1), &a,
            mask(a_mask));
  }

  // Decoder D: per block t = relu(bn_1(fc_0(a))), x += fc_1(t); a = relu(next CBN(x)).
  for (int i = 0; i < cfg.decoder_blocks; ++i) {
    const std::string name = block_name(i);
    product(name + ".fc_0", a, mask(a_mask), t, false, true, &fc0_scale_.at(name), &fc0_bias_.at(name), nullptr,
            nullptr, mask(t_mask));
    product(name + ".fc_1", t, mask(t_mask), x, true, false, nullptr, nullptr, &next_activation(-1, i), &a,
            mask(a_mask));
  }
  const Linear& head = layer("decoder.fc_out");
  GemmEpilogue e;
  e.bias = head.bias;
  e.sigmoid = what == Output::Probabilities;
  gemm(ctx_, Transpose::No, 1.0f, a, head.weight, 0.0f, out, e, mask(a_mask));
  count(a, head.weight, mask(a_mask));
}

}  // namespace rayonet

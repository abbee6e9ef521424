#include "core/model/encoder_inference.hpp"

#include <array>
#include <cmath>
#include <vector>

#include "core/model/encoder.hpp"
#include "core/ops/pool.hpp"

namespace rayonet {

EncoderInference::EncoderInference(Context& ctx, ModelWeights& weights) : ctx_(ctx), weights_(weights) {
  const NetworkLayers& layers = weights.layers();
  const auto fold = [&](const ConvBnLayer& layer) {
    const std::string& bn = layer.bn.name;
    const Tensor& w = weights.tensor(layer.conv.name + ".weight");
    const std::vector<float> weight = w.to_host(ctx), mean = weights.tensor(bn + ".running_mean").to_host(ctx),
                             var = weights.tensor(bn + ".running_var").to_host(ctx);
    const std::size_t channels = mean.size(), per_channel = weight.size() / channels;
    const std::vector<float> gamma = layer.bn.affine ? weights.tensor(bn + ".weight").to_host(ctx)
                                                     : std::vector<float>(channels, 1.0f),
                             beta = layer.bn.affine ? weights.tensor(bn + ".bias").to_host(ctx)
                                                    : std::vector<float>(channels, 0.0f);
    const double eps = weights.batchnorm(bn).eps;
    std::vector<float> folded(weight.size()), bias(channels);
    for (std::size_t c = 0; c < channels; ++c) {
      const double a = gamma[c] / std::sqrt(static_cast<double>(var[c]) + eps);
      for (std::size_t i = c * per_channel; i < (c + 1) * per_channel; ++i)
        folded[i] = static_cast<float>(a * weight[i]);
      bias[c] = static_cast<float>(beta[c] - mean[c] * a);
    }
    FoldedConv f;
    f.weight = Tensor::from_host(ctx, w.shape(), folded);
    f.bias = Tensor::from_host(ctx, {static_cast<std::int64_t>(channels)}, bias);
    f.params.stride = layer.conv.stride;
    f.params.padding = layer.conv.padding();
    convs_.emplace(layer.conv.name, std::move(f));
    return bias;
  };
  fold(layers.stem);
  for (const EncoderBlock& block : layers.encoder_blocks) {
    fold(block.conv1);
    const std::vector<float> conv2_bias = fold(block.conv2);
    if (!block.downsample) continue;
    std::vector<float> both = fold(*block.downsample);
    for (std::size_t c = 0; c < both.size(); ++c) both[c] += conv2_bias[c];
    shortcut_bias_.emplace(block.name, Tensor::from_host(ctx, {static_cast<std::int64_t>(both.size())}, both));
  }
}

const EncoderInference::FoldedConv& EncoderInference::conv(const std::string& name) const { return convs_.at(name); }

void EncoderInference::run_conv(const FoldedConv& f, const Tensor& x, const Tensor* bias, Tensor& y,
                                const Conv2dEpilogue& epilogue) {
  const Shape& ws = f.weight.shape();
  const int tile = ws[2] == ws[3] ? winograd_tile(ctx_.profile(), ws[1], ws[2], x.shape(), f.params,
                                                  WinogradCall::ForwardTransformedOnce)
                                  : 0;
  if (tile == 0) {
    conv2d_forward(ctx_, x, f.weight, bias, f.params, y, epilogue);
    return;
  }
  WinogradWeights& u = f.winograd[tile == 4 ? 1 : 0];
  if (u.u.empty()) u = winograd_weights(ctx_, f.weight, false, tile);
  winograd_forward(ctx_, x, u, bias, f.params, y, epilogue);
}

Tensor EncoderInference::run_conv(const FoldedConv& f, const Tensor& x, const Tensor* bias,
                                  const Conv2dEpilogue& epilogue) {
  const Shape& xs = x.shape();
  const Shape& ws = f.weight.shape();
  Tensor y = Tensor::empty(ctx_, {xs[0], ws[0], conv2d_output_size(xs[2], ws[2], f.params.stride, f.params.padding),
                                  conv2d_output_size(xs[3], ws[3], f.params.stride, f.params.padding)});
  run_conv(f, x, bias, y, epilogue);
  return y;
}

void EncoderInference::run(const Tensor& image, Tensor& z, Tensor& local) {
  const NetworkLayers& layers = weights_.layers();
  check_encoder_shapes("encoder inference", weights_.config(), image, z, local, true);

  // conv + BN + ReLU as one convolution, with the shortcut added before the ReLU when given.
  const auto conv_relu = [&](const ConvBnLayer& layer, const Tensor& x, const Tensor* residual) {
    const FoldedConv& f = conv(layer.conv.name);
    return run_conv(f, x, &f.bias, {residual, true});
  };

  // Stem: f0 = relu(bn1(conv1(x))), then the 3x3/2 max pool.
  const Tensor f0 = conv_relu(layers.stem, imagenet_normalize(ctx_, image), nullptr);
  Tensor x = maxpool2d_forward(ctx_, f0).output;

  // BasicBlocks: y = relu(bn2(conv2(a1)) + shortcut(x)), a1 = relu(bn1(conv1(x))).
  std::vector<Tensor> outputs;
  for (const EncoderBlock& block : layers.encoder_blocks) {
    const Tensor a1 = conv_relu(block.conv1, x, nullptr);
    if (block.downsample) {
      // y starts as the downsample's output with both biases, and conv2 adds onto it.
      const FoldedConv &down = conv(block.downsample->conv.name), &second = conv(block.conv2.conv.name);
      Tensor y = run_conv(down, x, &shortcut_bias_.at(block.name), {});
      run_conv(second, a1, nullptr, y, {&y, true});
      x = y;
    } else {
      x = conv_relu(block.conv2, a1, &x);
    }
    outputs.push_back(x);
  }

  Tensor pooled, h;
  global_feature_forward(ctx_, weights_, x, pooled, h, z);
  local_map_forward(ctx_, weights_, local_map_sources(outputs, f0), local);
}

}  // namespace rayonet

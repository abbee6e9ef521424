#include "core/model/layers.hpp"

#include <algorithm>

namespace rayonet {

namespace {

ConvBnLayer conv_bn(const std::string& conv, const std::string& bn, std::int64_t in, std::int64_t out, int kernel,
                    int stride) {
  ConvBnLayer l;
  l.conv = {conv, in, out, kernel, stride, false, ParamInit::KaimingNormalFanOut};
  l.bn = {bn, out, true};
  return l;
}

LinearLayer linear(const std::string& name, std::int64_t in, std::int64_t out, bool bias = true,
                   ParamInit weight_init = ParamInit::UniformFanIn) {
  return {name, in, out, bias, false, weight_init, ParamInit::UniformFanIn};
}

LinearLayer conv1d(const std::string& name, std::int64_t in, std::int64_t out,
                   ParamInit weight_init = ParamInit::UniformFanIn, ParamInit bias_init = ParamInit::UniformFanIn) {
  return {name, in, out, true, true, weight_init, bias_init};
}

// Condition weights zero, gamma's bias 1 and beta's 0: each CBN starts as the plain batch norm.
CbnLayer cbn(const std::string& name, std::int64_t condition, std::int64_t channels) {
  return {name, conv1d(name + ".conv_gamma", condition, channels, ParamInit::Zeros, ParamInit::Ones),
          conv1d(name + ".conv_beta", condition, channels, ParamInit::Zeros, ParamInit::Zeros),
          {name + ".bn", channels, false}};
}

}  // namespace

NetworkLayers network_layers(const ModelConfig& c) {
  c.validate();
  NetworkLayers n;
  const std::string trunk = kEncoderTrunk + ".";
  n.stem = conv_bn(trunk + "conv1", trunk + "bn1", 3, c.widths[0], 7, 2);
  std::int64_t in = c.widths[0];
  for (int stage = 0; stage < kEncoderStages; ++stage) {
    const std::int64_t out = c.widths[static_cast<std::size_t>(stage)];
    for (int block = 0; block < kBlocksPerStage; ++block) {
      const std::string name = trunk + "layer" + std::to_string(stage + 1) + "." + std::to_string(block);
      const int stride = stage > 0 && block == 0 ? 2 : 1;  // and a change of width
      EncoderBlock& b = n.encoder_blocks.emplace_back();
      b.name = name;
      b.conv1 = conv_bn(name + ".conv1", name + ".bn1", in, out, 3, stride);
      b.conv2 = conv_bn(name + ".conv2", name + ".bn2", out, out, 3, 1);
      if (stride != 1) b.downsample = conv_bn(name + ".downsample.0", name + ".downsample.1", in, out, 1, stride);
      in = out;
    }
  }
  n.fc = linear("encoder.fc", c.widths[3], c.global_dim);
  n.fc_global = linear("encoder.fc_global", c.global_dim, c.global_dim);
  n.conv_local = {"encoder.conv_local", c.local_concat_channels(), c.local_dim, 1, 1, true, ParamInit::UniformFanIn};

  in = c.mixer_in();
  for (int i = 0; i < c.mixer_blocks; ++i) {
    const std::string name = "decoder.fc_geo" + std::to_string(i + 1);
    const std::int64_t out = c.hidden_dim, hidden = std::min(in, out);
    MixerBlock& b = n.mixer.emplace_back();
    b.name = name;
    b.fc_0 = linear(name + ".fc_0", in, hidden);
    b.fc_1 = linear(name + ".fc_1", hidden, out, true, ParamInit::Zeros);
    if (in != out) b.shortcut = linear(name + ".shortcut", in, out, false);
    in = out;
  }
  const std::int64_t h = c.hidden_dim, cd = c.condition_dim();
  for (int i = 0; i < c.decoder_blocks; ++i) {
    const std::string name = "decoder.block" + std::to_string(i);
    n.decoder_blocks.push_back({name, cbn(name + ".bn_0", cd, h), cbn(name + ".bn_1", cd, h),
                                conv1d(name + ".fc_0", h, h), conv1d(name + ".fc_1", h, h, ParamInit::Zeros)});
  }
  n.head_bn = cbn("decoder.bn", cd, h);
  n.fc_out = conv1d("decoder.fc_out", h, c.samples);
  return n;
}

std::vector<const CbnLayer*> cbn_layers(const NetworkLayers& layers) {
  std::vector<const CbnLayer*> out;
  for (const DecoderBlock& b : layers.decoder_blocks) {
    out.push_back(&b.bn_0);
    out.push_back(&b.bn_1);
  }
  out.push_back(&layers.head_bn);
  return out;
}

}  // namespace rayonet

// The layers of Ray-ONet (SPEC section 1) in state_dict order, each with its checkpoint name,
// its kind (the struct that holds it) and its shapes from a ModelConfig. This is the one
// description of the architecture: the parameter table and with it the checkpoints
// (core/model/parameters), the encoder, the training decoder and the inference decoder all
// take their layers from network_layers(), so adding or renaming a layer is one edit in
// layers.cpp.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/model/config.hpp"

namespace rayonet {

enum class ParamInit {
  KaimingNormalFanOut,  // torchvision ResNet convolutions: N(0, sqrt(2 / fan_out))
  UniformFanIn,         // PyTorch Linear/Conv default: U(-1/sqrt(fan_in), 1/sqrt(fan_in))
  Zeros,
  Ones,
};

// The state_dict name of the encoder's ResNet-18 trunk, and the prefix of its tensors (what a
// converted torchvision ResNet-18 initialises).
inline const std::string kEncoderTrunk = "encoder.features";

// nn.Conv2d: weight [out, in, kernel, kernel], padded by kernel / 2 as ResNet's convs are.
struct Conv2dLayer {
  std::string name;
  std::int64_t in = 0, out = 0;
  int kernel = 1, stride = 1;
  bool bias = false;
  ParamInit weight_init = ParamInit::KaimingNormalFanOut;

  int padding() const { return kernel / 2; }
};

// BatchNorm1d / BatchNorm2d over `channels`: weight and bias when affine, then running_mean,
// running_var and num_batches_tracked.
struct BatchNormLayer {
  std::string name;
  std::int64_t channels = 0;
  bool affine = true;
};

// y = x W^T + b on rows: nn.Linear (weight [out, in]) or a kernel-1 nn.Conv1d (weight
// [out, in, 1], always with a bias).
struct LinearLayer {
  std::string name;
  std::int64_t in = 0, out = 0;
  bool bias = true;
  bool conv1d = false;
  ParamInit weight_init = ParamInit::UniformFanIn, bias_init = ParamInit::UniformFanIn;
};

// A bias-free convolution and the BatchNorm2d of its output.
struct ConvBnLayer {
  Conv2dLayer conv;
  BatchNormLayer bn;
};

// torchvision BasicBlock: y = relu(bn2(conv2(relu(bn1(conv1(x))))) + shortcut(x)), the
// shortcut being downsample (1x1 conv + BN) where the block halves the resolution and changes
// the width, else the identity.
struct EncoderBlock {
  std::string name;
  ConvBnLayer conv1, conv2;
  std::optional<ConvBnLayer> downsample;

  int stride() const { return conv1.conv.stride; }
};

// CBatchNorm1d: gamma = conv_gamma(c) and beta = conv_beta(c), one row per image, around a
// non-affine BatchNorm1d.
struct CbnLayer {
  std::string name;
  LinearLayer gamma, beta;
  BatchNormLayer bn;
};

// ResnetBlockFC of the mixer J: h = fc_0(relu(x)), out = shortcut(x) + fc_1(relu(h)); without
// a shortcut (in == out) it is the identity.
struct MixerBlock {
  std::string name;
  LinearLayer fc_0, fc_1;
  std::optional<LinearLayer> shortcut;
};

// CResnetBlockConv1d of the decoder D: h = fc_0(relu(bn_0(x, c))), out = x + fc_1(relu(bn_1(h, c))).
struct DecoderBlock {
  std::string name;
  CbnLayer bn_0, bn_1;
  LinearLayer fc_0, fc_1;
};

struct NetworkLayers {
  // Encoder H: f0 = relu(stem(x)), layer1..4 = blocks after the max pool, z = fc_global(fc(
  // avgpool(f4))), C = conv_local(concat(f0, up(layer1), up(layer2), up(layer3))).
  ConvBnLayer stem;
  std::vector<EncoderBlock> encoder_blocks;  // layer1.0, layer1.1, ..., layer4.1
  LinearLayer fc, fc_global;
  Conv2dLayer conv_local;
  // Mixer J and decoder D, then the head fc_out(relu(head_bn(x, c))).
  std::vector<MixerBlock> mixer;
  std::vector<DecoderBlock> decoder_blocks;
  CbnLayer head_bn;
  LinearLayer fc_out;
};

// ResNet-18's stages and blocks per stage: encoder_blocks[stage * kBlocksPerStage + block].
constexpr int kEncoderStages = 4, kBlocksPerStage = 2;

// The layers of the network `config` describes (validated first).
NetworkLayers network_layers(const ModelConfig& config);

// The CBNs in the order the residual stream meets them: block0.bn_0, block0.bn_1, ..., head_bn.
std::vector<const CbnLayer*> cbn_layers(const NetworkLayers& layers);

}  // namespace rayonet

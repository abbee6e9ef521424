#include "core/model/parameters.hpp"

namespace rayonet {

namespace {

// The tensors of each kind of layer, in the order PyTorch's modules register them.
class SpecBuilder {
 public:
  explicit SpecBuilder(std::vector<ParamSpec>& out) : out_(out) {}

  void conv2d(const std::string& module, const Conv2dLayer& l) {
    const std::int64_t area = static_cast<std::int64_t>(l.kernel) * l.kernel;
    add(module, l.name + ".weight", {l.out, l.in, l.kernel, l.kernel}, l.weight_init, l.in * area, l.out * area);
    if (l.bias) add(module, l.name + ".bias", {l.out}, ParamInit::UniformFanIn, l.in * area, l.out);
  }
  void linear(const std::string& module, const LinearLayer& l) {
    const Shape weight = l.conv1d ? Shape{l.out, l.in, 1} : Shape{l.out, l.in};
    add(module, l.name + ".weight", weight, l.weight_init, l.in, l.out);
    if (l.bias) add(module, l.name + ".bias", {l.out}, l.bias_init, l.in, l.out);
  }
  void batchnorm(const std::string& module, const BatchNormLayer& l) {
    if (l.affine) {
      add(module, l.name + ".weight", {l.channels}, ParamInit::Ones, 0, 0);
      add(module, l.name + ".bias", {l.channels}, ParamInit::Zeros, 0, 0);
    }
    add(module, l.name + ".running_mean", {l.channels}, ParamInit::Zeros, 0, 0, ParamKind::RunningMean);
    add(module, l.name + ".running_var", {l.channels}, ParamInit::Ones, 0, 0, ParamKind::RunningVar);
    add(module, l.name + ".num_batches_tracked", {}, ParamInit::Zeros, 0, 0, ParamKind::NumBatchesTracked);
  }
  void conv_bn(const std::string& module, const ConvBnLayer& l) {
    conv2d(module, l.conv);
    batchnorm(module, l.bn);
  }
  void cbn(const std::string& module, const CbnLayer& l) {
    linear(module, l.gamma);
    linear(module, l.beta);
    batchnorm(module, l.bn);
  }

 private:
  void add(const std::string& module, const std::string& name, Shape shape, ParamInit init, std::int64_t fan_in,
           std::int64_t fan_out, ParamKind kind = ParamKind::Trainable) {
    ParamSpec s;
    s.name = name;
    s.shape = std::move(shape);
    s.kind = kind;
    s.init = init;
    s.fan_in = fan_in;
    s.fan_out = fan_out;
    s.module = module;
    out_.push_back(std::move(s));
  }
  std::vector<ParamSpec>& out_;
};

}  // namespace

std::vector<ParamSpec> model_parameters(const ModelConfig& config) {
  const NetworkLayers n = network_layers(config);
  std::vector<ParamSpec> specs;
  SpecBuilder b(specs);
  b.conv_bn(kEncoderTrunk, n.stem);
  for (const EncoderBlock& block : n.encoder_blocks) {
    b.conv_bn(kEncoderTrunk, block.conv1);
    b.conv_bn(kEncoderTrunk, block.conv2);
    if (block.downsample) b.conv_bn(kEncoderTrunk, *block.downsample);
  }
  b.linear("encoder", n.fc);
  b.linear("encoder", n.fc_global);
  b.conv2d("encoder", n.conv_local);
  for (const MixerBlock& block : n.mixer) {
    b.linear("mixer", block.fc_0);
    b.linear("mixer", block.fc_1);
    if (block.shortcut) b.linear("mixer", *block.shortcut);
  }
  for (const DecoderBlock& block : n.decoder_blocks) {
    b.cbn("decoder", block.bn_0);
    b.cbn("decoder", block.bn_1);
    b.linear("decoder", block.fc_0);
    b.linear("decoder", block.fc_1);
  }
  b.cbn("decoder", n.head_bn);
  b.linear("decoder", n.fc_out);
  return specs;
}

std::int64_t count_trainable(const std::vector<ParamSpec>& specs) {
  std::int64_t n = 0;
  for (const auto& s : specs)
    if (s.trainable()) n += s.numel();
  return n;
}

}  // namespace rayonet

#include "core/model/parameters.hpp"

#include <algorithm>

namespace rayonet {

namespace {

class SpecBuilder {
 public:
  explicit SpecBuilder(std::vector<ParamSpec>& out) : out_(out) {}

  void conv2d(const std::string& module, const std::string& name, std::int64_t in, std::int64_t out, int k,
              bool bias, ParamInit init) {
    add(module, name + ".weight", {out, in, k, k}, init, in * k * k, out * k * k);
    if (bias) add(module, name + ".bias", {out}, ParamInit::UniformFanIn, in * k * k, out);
  }
  // nn.Linear: weight [out, in].
  void linear(const std::string& module, const std::string& name, std::int64_t in, std::int64_t out, bool bias,
              ParamInit weight_init = ParamInit::UniformFanIn) {
    add(module, name + ".weight", {out, in}, weight_init, in, out);
    if (bias) add(module, name + ".bias", {out}, ParamInit::UniformFanIn, in, out);
  }
  // nn.Conv1d with kernel size 1: weight [out, in, 1].
  void conv1d(const std::string& module, const std::string& name, std::int64_t in, std::int64_t out,
              ParamInit weight_init = ParamInit::UniformFanIn, ParamInit bias_init = ParamInit::UniformFanIn) {
    add(module, name + ".weight", {out, in, 1}, weight_init, in, out);
    add(module, name + ".bias", {out}, bias_init, in, out);
  }
  void batchnorm(const std::string& module, const std::string& name, std::int64_t channels, bool affine) {
    if (affine) {
      add(module, name + ".weight", {channels}, ParamInit::Ones, 0, 0);
      add(module, name + ".bias", {channels}, ParamInit::Zeros, 0, 0);
    }
    add(module, name + ".running_mean", {channels}, ParamInit::Zeros, 0, 0, ParamKind::RunningMean);
    add(module, name + ".running_var", {channels}, ParamInit::Ones, 0, 0, ParamKind::RunningVar);
    add(module, name + ".num_batches_tracked", {}, ParamInit::Zeros, 0, 0, ParamKind::NumBatchesTracked);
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

void resnet18(SpecBuilder& b, const ModelConfig& c) {
  const std::string m = "encoder.features";
  const std::string p = "encoder.features.";
  b.conv2d(m, p + "conv1", 3, c.widths[0], 7, false, ParamInit::KaimingNormalFanOut);
  b.batchnorm(m, p + "bn1", c.widths[0], true);
  std::int64_t in = c.widths[0];
  for (int stage = 0; stage < 4; ++stage) {
    const std::int64_t out = c.widths[stage];
    for (int block = 0; block < 2; ++block) {
      const std::string name = p + "layer" + std::to_string(stage + 1) + "." + std::to_string(block);
      const bool downsample = block == 0 && stage > 0;  // stride 2 and a channel change
      b.conv2d(m, name + ".conv1", in, out, 3, false, ParamInit::KaimingNormalFanOut);
      b.batchnorm(m, name + ".bn1", out, true);
      b.conv2d(m, name + ".conv2", out, out, 3, false, ParamInit::KaimingNormalFanOut);
      b.batchnorm(m, name + ".bn2", out, true);
      if (downsample) {
        b.conv2d(m, name + ".downsample.0", in, out, 1, false, ParamInit::KaimingNormalFanOut);
        b.batchnorm(m, name + ".downsample.1", out, true);
      }
      in = out;
    }
  }
}

// ResnetBlockFC: fc_0, fc_1 (zero-initialised weight), and a bias-free shortcut when in != out.
void resnet_block_fc(SpecBuilder& b, const std::string& name, std::int64_t in, std::int64_t out) {
  const std::int64_t hidden = std::min(in, out);
  b.linear("mixer", name + ".fc_0", in, hidden, true);
  b.linear("mixer", name + ".fc_1", hidden, out, true, ParamInit::Zeros);
  if (in != out) b.linear("mixer", name + ".shortcut", in, out, false);
}

// CBatchNorm1d: gamma and beta are 1x1 convolutions of the condition (weights zero, biases 1 and 0)
// around a non-affine BatchNorm1d.
void cbatchnorm(SpecBuilder& b, const std::string& name, std::int64_t c_dim, std::int64_t channels) {
  b.conv1d("decoder", name + ".conv_gamma", c_dim, channels, ParamInit::Zeros, ParamInit::Ones);
  b.conv1d("decoder", name + ".conv_beta", c_dim, channels, ParamInit::Zeros, ParamInit::Zeros);
  b.batchnorm("decoder", name + ".bn", channels, false);
}

}  // namespace

std::vector<ParamSpec> model_parameters(const ModelConfig& c) {
  c.validate();
  std::vector<ParamSpec> specs;
  SpecBuilder b(specs);
  resnet18(b, c);
  b.linear("encoder", "encoder.fc", c.widths[3], c.global_dim, true);
  b.linear("encoder", "encoder.fc_global", c.global_dim, c.global_dim, true);
  b.conv2d("encoder", "encoder.conv_local", c.local_concat_channels(), c.local_dim, 1, true, ParamInit::UniformFanIn);

  std::int64_t in = c.mixer_in();
  for (int i = 0; i < c.mixer_blocks; ++i) {
    resnet_block_fc(b, "decoder.fc_geo" + std::to_string(i + 1), in, c.hidden_dim);
    in = c.hidden_dim;
  }
  const std::int64_t h = c.hidden_dim, cd = c.condition_dim();
  for (int i = 0; i < c.decoder_blocks; ++i) {
    const std::string name = "decoder.block" + std::to_string(i);
    cbatchnorm(b, name + ".bn_0", cd, h);
    cbatchnorm(b, name + ".bn_1", cd, h);
    b.conv1d("decoder", name + ".fc_0", h, h);
    b.conv1d("decoder", name + ".fc_1", h, h, ParamInit::Zeros);
  }
  cbatchnorm(b, "decoder.bn", cd, h);
  b.conv1d("decoder", "decoder.fc_out", h, c.samples);
  return specs;
}

std::int64_t count_trainable(const std::vector<ParamSpec>& specs) {
  std::int64_t n = 0;
  for (const auto& s : specs)
    if (s.trainable()) n += s.numel();
  return n;
}

}  // namespace rayonet

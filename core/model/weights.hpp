// The network's tensors on the device. Trainable parameters live in one flat buffer (and
// their gradients in another of the same layout), so the optimiser and gradient zeroing are
// single launches; each named parameter is a view into it. BatchNorm running statistics
// live in a second flat buffer, gathered per layer into BatchNormStates (whose
// num_batches_tracked counters stay on the host).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/io/safetensors.hpp"
#include "core/model/config.hpp"
#include "core/model/layers.hpp"
#include "core/model/parameters.hpp"
#include "core/ops/batchnorm.hpp"
#include "core/tensor.hpp"

namespace rayonet {

// Whether a model has a gradient buffer: training needs one; inference does not, and would
// only allocate and zero 4 bytes per parameter (56 MB, and their first-touch page faults).
enum class Gradients { Kept, None };

class ModelWeights {
 public:
  ModelWeights(Context& ctx, const ModelConfig& config, Gradients gradients = Gradients::Kept);

  const ModelConfig& config() const { return config_; }
  // The layers of config(), whose names the accessors below take.
  const NetworkLayers& layers() const { return layers_; }
  const std::vector<ParamSpec>& specs() const { return specs_; }

  // A trainable parameter or a running statistic by its state_dict name; throws Error naming
  // the tensor when it does not exist.
  const Tensor& tensor(const std::string& name) const;
  // The gradient of a trainable parameter (same shape, in the flat gradient buffer); throws
  // Error for a model made with Gradients::None.
  const Tensor& grad(const std::string& name) const;
  // The running statistics of a BatchNorm layer by its name, e.g. "encoder.features.bn1" or
  // "decoder.block0.bn_0.bn"; its tensors are views of running_mean / running_var.
  BatchNormState& batchnorm(const std::string& bn_name);
  std::int64_t& num_batches_tracked(const std::string& bn_name) { return batchnorm(bn_name).num_batches_tracked; }

  const Tensor& flat_params() const { return params_; }
  const Tensor& flat_grads() const { return grads_; }  // empty with Gradients::None
  bool has_gradients() const { return !grads_.empty(); }
  // Every BatchNorm running mean and variance, in one buffer (the BatchNorm states view it).
  const Tensor& flat_stats() const { return stats_; }
  // The BatchNorm layers by name (their num_batches_tracked counters live on the host).
  std::map<std::string, BatchNormState>& batchnorms() { return batchnorms_; }
  std::int64_t trainable_count() const { return params_.numel(); }

  // SPEC initialisation (torchvision ResNet convs: Kaiming normal fan-out; Linear/Conv
  // default uniform fan-in; zero fc_1, conv_gamma and conv_beta weights; gamma bias 1; BN
  // gamma 1, beta 0, running mean 0, var 1). Each tensor draws from its own stream seeded by
  // (seed, name), so the result does not depend on tensor order.
  void initialize(Context& ctx, std::uint64_t seed);

  // The state_dict as host tensors (F32, or F16 for compact shipping; counters are I64).
  TensorFile to_tensor_file(Context& ctx, DType float_dtype = DType::F32) const;
  // Loads every tensor of the state_dict whose name starts with `prefix` (all of them by
  // default; "encoder.features." loads a converted ImageNet ResNet-18). Missing names, names
  // outside the model or the prefix, wrong shapes or dtypes, and non-finite values are Errors
  // that name the tensor; nothing is changed on error.
  void load_tensor_file(Context& ctx, const TensorFile& file, const std::string& prefix = "");

 private:
  ModelConfig config_;
  NetworkLayers layers_;
  std::vector<ParamSpec> specs_;
  Tensor params_, grads_, stats_;
  std::map<std::string, Tensor> tensors_;
  std::map<std::string, Tensor> grad_views_;
  std::map<std::string, BatchNormState> batchnorms_;
};

}  // namespace rayonet

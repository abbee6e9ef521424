// The named tensors of Ray-ONet: every parameter and buffer of the reference state_dict, with
// its shape and initialisation, as the layers of core/model/layers give them. Names match the
// reference exactly, so a checkpoint key says which layer owns it (e.g.
// encoder.features.layer1.0.conv1.weight, decoder.block0.bn_0.conv_gamma.weight).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/model/config.hpp"
#include "core/model/layers.hpp"
#include "core/tensor.hpp"

namespace rayonet {

enum class ParamKind {
  Trainable,          // weights and biases
  RunningMean,        // BatchNorm buffers ...
  RunningVar,
  NumBatchesTracked,  // int64 scalar in the reference
};

struct ParamSpec {
  std::string name;
  Shape shape;
  ParamKind kind = ParamKind::Trainable;
  ParamInit init = ParamInit::Zeros;
  std::int64_t fan_in = 0;
  std::int64_t fan_out = 0;
  std::string module;  // "encoder.features", "encoder", "mixer" or "decoder", for parameter tables

  std::int64_t numel() const { return shape_numel(shape); }
  bool trainable() const { return kind == ParamKind::Trainable; }
};

// All named tensors of the network in state_dict order.
std::vector<ParamSpec> model_parameters(const ModelConfig& config);

// Trainable parameters only, summed.
std::int64_t count_trainable(const std::vector<ParamSpec>& specs);

}  // namespace rayonet

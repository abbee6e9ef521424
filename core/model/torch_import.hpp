// PyTorch checkpoints into rayonet's: the state_dict of an Occupancy Networks / Ray-ONet
// checkpoint (its names are the reference's, so they map 1:1), and a torchvision ResNet-18
// state dict as the encoder init that `rayonet train --init-encoder` reads.
#pragma once

#include <string>

#include "core/io/torch_checkpoint.hpp"
#include "core/model/config.hpp"

namespace rayonet {

// The state_dict in a checkpoint: the top-level entry `key` when given; else the "model" or
// "state_dict" entry when the top-level dict has one; else the top-level dict itself. A
// "module." prefix on every name (nn.DataParallel) is stripped.
TensorFile torch_state_dict(const TorchCheckpoint& checkpoint, const std::string& key = "");

// Compares `state` with the model of `config` (only the names under `prefix` when given):
// one Error, starting with `source`, names every missing, unexpected and mis-shaped or
// mis-typed tensor (F32, and I64 for the BatchNorm counters).
void check_state_dict(const TensorFile& state, const ModelConfig& config, const std::string& source,
                      const std::string& prefix = "");

// Whether `state` has torchvision ResNet's names (conv1.weight, layer1.0.conv1.weight, ...).
bool is_torchvision_resnet(const TensorFile& state);

// A torchvision ResNet-18 state dict as encoder-init tensors: the classifier (fc.*) dropped,
// every other name under "encoder.features.", checked against the trunk of `config`.
TensorFile torchvision_encoder_init(const TensorFile& state, const ModelConfig& config, const std::string& source);

}  // namespace rayonet

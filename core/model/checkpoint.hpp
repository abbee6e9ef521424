// Checkpoints: one safetensors file holding the state_dict under the reference names, the
// optimiser state under "optimizer.*" (when saved), and metadata (config, training step,
// rayonet version). One file, written atomically, so weights and optimiser state can never
// come from different steps. Weights-only files (e.g. fp16 for distribution) omit "optimizer.*";
// PyTorch loads either with load_state_dict(..., strict=False) after dropping "optimizer.*".
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "core/model/weights.hpp"

namespace rayonet {

// Adam moments over the flat parameter buffer, and the number of steps taken.
struct OptimizerState {
  Tensor m, v;  // [trainable parameters]
  std::int64_t step = 0;

  static OptimizerState zeros(Context& ctx, const ModelWeights& weights);
};

struct CheckpointSaveOptions {
  DType float_dtype = DType::F32;             // F16 halves the size, for shipping models
  const OptimizerState* optimizer = nullptr;  // saved when given
  std::int64_t training_step = 0;
  std::map<std::string, std::string> metadata;  // extra metadata (e.g. RNG state, run info)
};

void save_checkpoint(Context& ctx, const std::string& path, const ModelWeights& weights,
                     const CheckpointSaveOptions& options = {});

struct CheckpointContents {
  std::map<std::string, std::string> metadata;
  std::int64_t training_step = 0;
  bool has_optimizer = false;
};

// The model configuration a checkpoint records (the default when it records none).
ModelConfig checkpoint_config(const std::string& path);

// Loads the weights (and the optimiser state when `optimizer` is given; the file must then
// contain one). Every name, shape and dtype is checked first; a mismatch is an Error naming
// the tensor and nothing is changed.
CheckpointContents load_checkpoint(Context& ctx, const std::string& path, ModelWeights& weights,
                                   OptimizerState* optimizer = nullptr);

}  // namespace rayonet

namespace rayonet {

// Loads the ResNet-18 trunk (encoder.features.*) from a file written by `rayonet import
// --encoder-init` (core/model/torch_import.hpp), for `rayonet train --init-encoder`. The model's
// widths must be the file's (ResNet-18's for an ImageNet ResNet-18: the default config).
void load_encoder_init(Context& ctx, const std::string& path, ModelWeights& weights);

}  // namespace rayonet

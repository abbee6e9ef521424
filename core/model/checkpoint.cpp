#include "core/model/checkpoint.hpp"

#include <nlohmann/json.hpp>

#include "rayonet/version.hpp"

namespace rayonet {

namespace {

const std::string kOptimizerPrefix = "optimizer.";

ModelConfig config_from_metadata(const std::map<std::string, std::string>& metadata, const std::string& path) {
  const auto it = metadata.find("config");
  if (it == metadata.end()) return ModelConfig{};
  try {
    return nlohmann::json::parse(it->second).get<ModelConfig>();
  } catch (const nlohmann::json::exception& e) {
    throw Error("'" + path + "': the config metadata is not valid JSON: " + e.what());
  }
}

std::int64_t parse_step(const std::map<std::string, std::string>& metadata, const std::string& path) {
  const auto it = metadata.find("training_step");
  if (it == metadata.end()) return 0;
  try {
    return std::stoll(it->second);
  } catch (const std::exception&) {
    throw Error("'" + path + "': training_step metadata '" + it->second + "' is not an integer");
  }
}

}  // namespace

OptimizerState OptimizerState::zeros(Context& ctx, const ModelWeights& weights) {
  OptimizerState s;
  s.m = Tensor::zeros(ctx, {weights.trainable_count()});
  s.v = Tensor::zeros(ctx, {weights.trainable_count()});
  return s;
}

void save_checkpoint(Context& ctx, const std::string& path, const ModelWeights& weights,
                     const CheckpointSaveOptions& options) {
  TensorFile file = weights.to_tensor_file(ctx, options.float_dtype);
  for (const auto& [k, v] : options.metadata) file.metadata[k] = v;
  file.metadata["rayonet_version"] = RAYONET_VERSION;
  file.metadata["training_step"] = std::to_string(options.training_step);
  if (const OptimizerState* opt = options.optimizer) {
    if (opt->m.numel() != weights.trainable_count() || opt->v.numel() != weights.trainable_count())
      throw Error("save_checkpoint: optimizer state does not match the model's parameter count");
    // Moments stay F32 whatever the weights' dtype: resuming must continue exactly.
    file.tensors.push_back({kOptimizerPrefix + "adam.m", DType::F32, opt->m.shape(), opt->m.to_host(ctx), {}});
    file.tensors.push_back({kOptimizerPrefix + "adam.v", DType::F32, opt->v.shape(), opt->v.to_host(ctx), {}});
    file.tensors.push_back({kOptimizerPrefix + "adam.step", DType::I64, {}, {}, {opt->step}});
  }
  save_safetensors(path, file);
}

ModelConfig checkpoint_config(const std::string& path) {
  return config_from_metadata(load_safetensors(path).metadata, path);
}

CheckpointContents load_checkpoint(Context& ctx, const std::string& path, ModelWeights& weights,
                                   OptimizerState* optimizer) {
  TensorFile file = load_safetensors(path);
  const ModelConfig config = config_from_metadata(file.metadata, path);
  if (nlohmann::json(config) != nlohmann::json(weights.config()))
    throw Error("'" + path + "' was saved with model config " + nlohmann::json(config).dump() +
                ", which differs from this model's " + nlohmann::json(weights.config()).dump());

  TensorFile state;
  state.metadata = file.metadata;
  std::map<std::string, const HostTensor*> opt;
  for (auto& t : file.tensors) {
    if (t.name.rfind(kOptimizerPrefix, 0) == 0)
      opt[t.name.substr(kOptimizerPrefix.size())] = &t;
    else
      state.tensors.push_back(t);
  }
  CheckpointContents contents;
  contents.metadata = file.metadata;
  contents.training_step = parse_step(file.metadata, path);
  contents.has_optimizer = !opt.empty();

  if (optimizer) {
    const auto tensor = [&](const std::string& name, DType dtype, const Shape& shape) -> const HostTensor& {
      const auto it = opt.find(name);
      if (it == opt.end()) throw Error("'" + path + "' holds no optimizer state (" + kOptimizerPrefix + name + ")");
      if (it->second->dtype != dtype || it->second->shape != shape)
        throw Error("'" + path + "': " + kOptimizerPrefix + name + " is " + dtype_name(it->second->dtype) + " " +
                    shape_string(it->second->shape) + ", expected " + dtype_name(dtype) + " " + shape_string(shape));
      return *it->second;
    };
    const Shape flat{weights.trainable_count()};
    const HostTensor& m = tensor("adam.m", DType::F32, flat);
    const HostTensor& v = tensor("adam.v", DType::F32, flat);
    const HostTensor& step = tensor("adam.step", DType::I64, {});
    try {
      weights.load_tensor_file(ctx, state);
    } catch (const Error& e) {
      throw Error("'" + path + "': " + e.what());
    }
    if (optimizer->m.numel() != weights.trainable_count()) *optimizer = OptimizerState::zeros(ctx, weights);
    ctx.write(optimizer->m.buffer(), m.values.data());
    ctx.write(optimizer->v.buffer(), v.values.data());
    optimizer->step = step.ints.at(0);
    return contents;
  }
  try {
    weights.load_tensor_file(ctx, state);
  } catch (const Error& e) {
    throw Error("'" + path + "': " + e.what());
  }
  return contents;
}

}  // namespace rayonet

namespace rayonet {

void load_encoder_init(Context& ctx, const std::string& path, ModelWeights& weights) {
  try {
    weights.load_tensor_file(ctx, load_safetensors(path), kEncoderTrunk + ".");
  } catch (const Error& e) {
    throw Error("cannot initialise the encoder from '" + path + "': " + e.what());
  }
}

}  // namespace rayonet

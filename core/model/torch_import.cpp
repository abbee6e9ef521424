#include "core/model/torch_import.hpp"

#include <map>
#include <nlohmann/json.hpp>

#include "core/model/parameters.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

const std::string kDataParallel = "module.";
const std::string kTrunk = kEncoderTrunk + ".";

bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

// "a, b, c and 12 more": an error message lists a handful of names, not 238.
std::string some_names(const std::vector<std::string>& names) {
  constexpr std::size_t kShown = 8;
  std::string list;
  for (std::size_t i = 0; i < names.size() && i < kShown; ++i) list += (i ? ", " : "") + names[i];
  if (names.size() > kShown) list += " and " + std::to_string(names.size() - kShown) + " more";
  return list;
}

}  // namespace

TensorFile torch_state_dict(const TorchCheckpoint& checkpoint, const std::string& key) {
  const PickleValue& root = checkpoint.root();
  const PickleValue* dict = &root;
  if (!key.empty()) {
    dict = root.find(key);
    if (!dict) throw Error(checkpoint.source() + " has no top-level entry '" + key + "'");
  } else if (const PickleValue* model = root.find("model"); model && model->kind == PickleValue::Kind::Dict) {
    dict = model;
  } else if (const PickleValue* state = root.find("state_dict"); state && state->kind == PickleValue::Kind::Dict) {
    dict = state;
  }
  TensorFile file = checkpoint.tensors(*dict);
  bool parallel = !file.tensors.empty();
  for (const HostTensor& t : file.tensors) parallel = parallel && starts_with(t.name, kDataParallel);
  if (parallel)
    for (HostTensor& t : file.tensors) t.name = t.name.substr(kDataParallel.size());
  return file;
}

void check_state_dict(const TensorFile& state, const ModelConfig& config, const std::string& source,
                      const std::string& prefix) {
  std::map<std::string, const HostTensor*> given;
  for (const HostTensor& t : state.tensors) given[t.name] = &t;
  std::vector<std::string> missing, wrong;
  for (const ParamSpec& spec : model_parameters(config)) {
    if (!starts_with(spec.name, prefix)) continue;
    const auto it = given.find(spec.name);
    if (it == given.end()) {
      missing.push_back(spec.name);
      continue;
    }
    const HostTensor& t = *it->second;
    const DType dtype = spec.kind == ParamKind::NumBatchesTracked ? DType::I64 : DType::F32;
    if (t.shape != spec.shape || t.dtype != dtype)
      wrong.push_back(spec.name + " (" + (t.dtype == DType::I64 ? "integer " : "") + shape_string(t.shape) +
                      ", expected " + (dtype == DType::I64 ? "integer " : "") + shape_string(spec.shape) + ")");
    given.erase(it);
  }
  std::vector<std::string> unexpected;
  for (const auto& [name, t] : given) unexpected.push_back(name);
  if (missing.empty() && wrong.empty() && unexpected.empty()) return;
  std::string problems;
  if (!missing.empty()) problems += "; missing " + std::to_string(missing.size()) + ": " + some_names(missing);
  if (!unexpected.empty())
    problems += "; unexpected " + std::to_string(unexpected.size()) + ": " + some_names(unexpected);
  if (!wrong.empty()) problems += "; mis-shaped " + std::to_string(wrong.size()) + ": " + some_names(wrong);
  throw Error(source + " does not match the model config " + nlohmann::json(config).dump() + ": " + problems.substr(2));
}

bool is_torchvision_resnet(const TensorFile& state) {
  return state.find("conv1.weight") && state.find("bn1.running_mean") && state.find("layer1.0.conv1.weight");
}

TensorFile torchvision_encoder_init(const TensorFile& state, const ModelConfig& config, const std::string& source) {
  if (!is_torchvision_resnet(state))
    throw Error(source + " is not a torchvision ResNet state dict (no conv1.weight, bn1.running_mean, "
                         "layer1.0.conv1.weight)");
  TensorFile trunk;
  for (const HostTensor& t : state.tensors) {
    if (starts_with(t.name, "fc.")) continue;  // the ImageNet classifier; rayonet's encoder.fc is its own
    trunk.tensors.push_back(t);
    trunk.tensors.back().name = kTrunk + t.name;
  }
  check_state_dict(trunk, config, source + " (as the encoder's ResNet trunk, " + kTrunk + "*)", kTrunk);
  trunk.metadata["source"] = "torchvision resnet18";
  trunk.metadata["converter"] = "rayonet import";
  return trunk;
}

}  // namespace rayonet

#include "core/model/weights.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "runtime/hash.hpp"

namespace rayonet {

namespace {

const std::string kCounterSuffix = ".num_batches_tracked";

std::string bn_name_of(const std::string& counter_name) {
  return counter_name.substr(0, counter_name.size() - kCounterSuffix.size());
}

std::vector<float> initial_values(const ParamSpec& s, std::uint64_t seed) {
  std::vector<float> v(static_cast<std::size_t>(s.numel()));
  std::mt19937_64 rng(fnv1a64(s.name, seed));
  switch (s.init) {
    case ParamInit::Zeros:
      break;
    case ParamInit::Ones:
      std::fill(v.begin(), v.end(), 1.0f);
      break;
    case ParamInit::KaimingNormalFanOut: {
      std::normal_distribution<double> dist(0.0, std::sqrt(2.0 / static_cast<double>(s.fan_out)));
      for (float& x : v) x = static_cast<float>(dist(rng));
      break;
    }
    case ParamInit::UniformFanIn: {
      const double bound = 1.0 / std::sqrt(static_cast<double>(s.fan_in));
      std::uniform_real_distribution<double> dist(-bound, bound);
      for (float& x : v) x = static_cast<float>(dist(rng));
      break;
    }
  }
  return v;
}

}  // namespace

ModelWeights::ModelWeights(Context& ctx, const ModelConfig& config, Gradients gradients)
    : config_(config), layers_(network_layers(config)), specs_(model_parameters(config)) {
  std::int64_t n_params = 0, n_stats = 0;
  for (const auto& s : specs_) {
    if (s.trainable())
      n_params += s.numel();
    else if (s.kind != ParamKind::NumBatchesTracked)
      n_stats += s.numel();
  }
  params_ = Tensor::zeros(ctx, {n_params});
  if (gradients == Gradients::Kept) grads_ = Tensor::zeros(ctx, {n_params});
  stats_ = Tensor::zeros(ctx, {n_stats});
  std::int64_t p = 0, st = 0;
  for (const auto& s : specs_) {
    const auto n = static_cast<std::size_t>(s.numel());
    if (s.trainable()) {
      tensors_.emplace(s.name, Tensor(s.shape, params_.buffer().slice(static_cast<std::size_t>(p), n)));
      if (has_gradients())
        grad_views_.emplace(s.name, Tensor(s.shape, grads_.buffer().slice(static_cast<std::size_t>(p), n)));
      p += s.numel();
    } else if (s.kind == ParamKind::NumBatchesTracked) {
      // Specs list running_mean, running_var, then the counter: the layer is complete here.
      const std::string bn = bn_name_of(s.name);
      BatchNormState state;
      state.running_mean = tensors_.at(bn + ".running_mean");
      state.running_var = tensors_.at(bn + ".running_var");
      batchnorms_.emplace(bn, state);
    } else {
      tensors_.emplace(s.name, Tensor(s.shape, stats_.buffer().slice(static_cast<std::size_t>(st), n)));
      st += s.numel();
    }
  }
}

const Tensor& ModelWeights::tensor(const std::string& name) const {
  const auto it = tensors_.find(name);
  if (it == tensors_.end()) throw Error("the model has no tensor named '" + name + "'");
  return it->second;
}

const Tensor& ModelWeights::grad(const std::string& name) const {
  if (!has_gradients()) throw Error("the model was made without gradients (for inference): no gradient of '" + name + "'");
  const auto it = grad_views_.find(name);
  if (it == grad_views_.end()) throw Error("the model has no trainable parameter named '" + name + "'");
  return it->second;
}

BatchNormState& ModelWeights::batchnorm(const std::string& bn_name) {
  const auto it = batchnorms_.find(bn_name);
  if (it == batchnorms_.end()) throw Error("the model has no BatchNorm named '" + bn_name + "'");
  return it->second;
}

void ModelWeights::initialize(Context& ctx, std::uint64_t seed) {
  for (const auto& s : specs_) {
    if (s.kind == ParamKind::NumBatchesTracked) {
      batchnorms_.at(bn_name_of(s.name)).num_batches_tracked = 0;
      continue;
    }
    const std::vector<float> v = initial_values(s, seed);
    ctx.write(tensors_.at(s.name).buffer(), v.data());
  }
  if (has_gradients()) ctx.fill(grads_.buffer(), 0.0f);
}

TensorFile ModelWeights::to_tensor_file(Context& ctx, DType float_dtype) const {
  TensorFile file;
  nlohmann::json config = config_;
  file.metadata["config"] = config.dump();
  file.metadata["format"] = "pt";
  for (const auto& s : specs_) {
    HostTensor t;
    t.name = s.name;
    t.shape = s.shape;
    if (s.kind == ParamKind::NumBatchesTracked) {
      t.dtype = DType::I64;
      t.ints = {batchnorms_.at(bn_name_of(s.name)).num_batches_tracked};
    } else {
      t.dtype = float_dtype;
      t.values = tensors_.at(s.name).to_host(ctx);
    }
    file.tensors.push_back(std::move(t));
  }
  return file;
}

void ModelWeights::load_tensor_file(Context& ctx, const TensorFile& file, const std::string& prefix) {
  const auto wanted = [&](const std::string& name) { return name.rfind(prefix, 0) == 0; };
  // Validate everything before writing anything, so a bad file leaves the weights unchanged.
  std::map<std::string, const HostTensor*> by_name;
  for (const auto& t : file.tensors) by_name[t.name] = &t;
  std::vector<std::string> problems;
  for (const auto& s : specs_) {
    if (!wanted(s.name)) continue;
    const auto it = by_name.find(s.name);
    if (it == by_name.end()) {
      problems.push_back("missing tensor " + s.name);
      continue;
    }
    const HostTensor& t = *it->second;
    if (t.shape != s.shape) {
      problems.push_back(s.name + " has shape " + shape_string(t.shape) + ", expected " + shape_string(s.shape));
      continue;
    }
    const bool want_int = s.kind == ParamKind::NumBatchesTracked;
    // Exactly the dtypes whose values land where the copy below reads them (a U8 tensor has
    // no `values`).
    const bool float_dtype = t.dtype == DType::F32 || t.dtype == DType::F16;
    if (want_int ? t.dtype != DType::I64 : !float_dtype) {
      problems.push_back(s.name + " has dtype " + dtype_name(t.dtype) + ", expected " + (want_int ? "I64" : "F32 or F16"));
      continue;
    }
    for (float x : t.values)
      if (!std::isfinite(x)) {
        problems.push_back(s.name + " contains a non-finite value");
        break;
      }
    by_name.erase(it);
  }
  for (const auto& [name, t] : by_name) problems.push_back("unexpected tensor " + name);
  if (!problems.empty()) {
    std::string msg = "checkpoint does not match the model (" + std::to_string(problems.size()) + " problem(s)):";
    for (std::size_t i = 0; i < problems.size() && i < 10; ++i) msg += "\n  " + problems[i];
    if (problems.size() > 10) msg += "\n  ...";
    throw Error(msg);
  }
  for (const auto& s : specs_) {
    if (!wanted(s.name)) continue;
    const HostTensor& t = *file.find(s.name);
    if (s.kind == ParamKind::NumBatchesTracked)
      batchnorms_.at(bn_name_of(s.name)).num_batches_tracked = t.ints.at(0);
    else
      ctx.write(tensors_.at(s.name).buffer(), t.values.data());
  }
}

}  // namespace rayonet

// rayonet info [--model FILE] [--json]: parameter counts per module of the network.
#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

#include "core/io/safetensors.hpp"
#include "core/model/parameters.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

namespace {

struct InfoArgs {
  std::string model;
  bool json = false;
};

const std::vector<std::pair<std::string, std::string>> kModules = {
    {"encoder.features", "ResNet-18 trunk (encoder.features)"},
    {"encoder", "encoder heads (fc, fc_global, conv_local)"},
    {"mixer", "local context mixer (decoder.fc_geo*)"},
    {"decoder", "CBN occupancy decoder (decoder.block*, bn, fc_out)"},
};

// The config a checkpoint was trained with (metadata key "config"), else the default.
ModelConfig config_of(const TensorFile& file) {
  const auto it = file.metadata.find("config");
  if (it == file.metadata.end()) return ModelConfig{};
  try {
    return nlohmann::json::parse(it->second).get<ModelConfig>();
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(std::string("the checkpoint's config metadata is not JSON: ") + e.what());
  }
}

void run_info(const InfoArgs& args) {
  ModelConfig config;
  TensorFile file;
  if (!args.model.empty()) {
    file = load_safetensors(args.model);
    config = config_of(file);
  }
  const auto specs = model_parameters(config);
  std::map<std::string, std::int64_t> params, tensors;
  std::int64_t buffers = 0;
  std::vector<std::string> problems;
  for (const auto& s : specs) {
    if (s.trainable()) {
      params[s.module] += s.numel();
      tensors[s.module]++;
    } else {
      buffers += s.numel();
    }
    if (!args.model.empty()) {
      const HostTensor* t = file.find(s.name);
      if (!t)
        problems.push_back("missing " + s.name);
      else if (t->shape != s.shape)
        problems.push_back(s.name + " has shape " + shape_string(t->shape) + ", expected " + shape_string(s.shape));
    }
  }
  const std::int64_t total = count_trainable(specs);

  if (args.json) {
    nlohmann::json out = {{"config", config}, {"total_parameters", total}, {"buffer_values", buffers}};
    for (const auto& [key, label] : kModules)
      out["modules"][key] = {{"parameters", params[key]}, {"tensors", tensors[key]}, {"description", label}};
    if (!args.model.empty()) {
      out["model"] = args.model;
      out["problems"] = problems;
    }
    std::cout << out.dump(2) << "\n";
  } else {
    if (!args.model.empty()) std::printf("model: %s\n", args.model.c_str());
    std::printf("%-52s %8s %12s\n", "module", "tensors", "parameters");
    for (const auto& [key, label] : kModules)
      std::printf("%-52s %8lld %12lld\n", label.c_str(), static_cast<long long>(tensors[key]),
                  static_cast<long long>(params[key]));
    std::printf("%-52s %8s %12lld  (%.2f M)\n", "total trainable", "", static_cast<long long>(total), total / 1e6);
    std::printf("%-52s %8s %12lld\n", "BatchNorm running statistics (not trained)", "", static_cast<long long>(buffers));
    for (const auto& p : problems) std::printf("problem: %s\n", p.c_str());
  }
  if (!problems.empty())
    throw Error("'" + args.model + "' does not match the model: " + std::to_string(problems.size()) + " problem(s)");
}

}  // namespace

void add_info_command(CLI::App& app, const GlobalOptions&) {
  CLI::App* cmd = app.add_subcommand("info", "Parameter counts per module (of the default model or a checkpoint)");
  auto args = std::make_shared<InfoArgs>();
  cmd->add_option("--model", args->model, "A safetensors checkpoint")->check(CLI::ExistingFile);
  cmd->add_flag("--json", args->json, "Print JSON");
  cmd->callback([args] { run_info(*args); });
}

}  // namespace rayonet::tools

// rayonet import CHECKPOINT.pt|.pth -o OUT.safetensors [--key K] [--config FILE] [--encoder-init]:
// a PyTorch checkpoint read without Python (core/io/torch_checkpoint.hpp). An Occupancy
// Networks / Ray-ONet checkpoint (its "model" entry, or a bare state_dict) becomes a rayonet
// checkpoint of the same weights; a torchvision ResNet-18 state dict (--encoder-init, or
// recognised by its names) becomes the file `rayonet train --init-encoder` reads.
#include <cstdio>
#include <filesystem>

#include "core/io/torch_checkpoint.hpp"
#include "core/model/checkpoint.hpp"
#include "core/model/torch_import.hpp"
#include "core/train/train_config.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

namespace {

struct ImportArgs {
  std::string input, output, key, config;
  bool encoder_init = false;
};

void run_import(const GlobalOptions& global, const ImportArgs& a) {
  const ModelConfig config = a.config.empty() ? ModelConfig{} : load_train_config(a.config).model;
  const TorchCheckpoint checkpoint = read_torch_checkpoint(a.input);
  const TensorFile state = torch_state_dict(checkpoint, a.key);
  if (a.encoder_init || is_torchvision_resnet(state)) {
    const TensorFile trunk = torchvision_encoder_init(state, config, checkpoint.source());
    save_safetensors(a.output, trunk);
    std::printf("%s -> %s: encoder init, %zu ResNet trunk tensors (for rayonet train --init-encoder)\n",
                a.input.c_str(), a.output.c_str(), trunk.tensors.size());
    return;
  }
  check_state_dict(state, config, checkpoint.source());
  Context ctx(global.device);
  ModelWeights weights(ctx, config);
  weights.load_tensor_file(ctx, state);
  CheckpointSaveOptions o;
  o.metadata["imported_from"] = std::filesystem::path(a.input).filename().string();
  save_checkpoint(ctx, a.output, weights, o);
  std::printf("%s -> %s: %zu tensors, %lld trainable values\n", a.input.c_str(), a.output.c_str(),
              state.tensors.size(), static_cast<long long>(weights.trainable_count()));
}

}  // namespace

void add_import_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd = app.add_subcommand(
      "import", "Convert a PyTorch checkpoint (.pt/.pth, e.g. the authors' model_best.pt) into a rayonet checkpoint");
  auto a = std::make_shared<ImportArgs>();
  cmd->add_option("checkpoint", a->input, "PyTorch checkpoint (either torch.save format)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->output, "Output file (.safetensors)")->required();
  cmd->add_option("--key", a->key,
                  "Top-level entry holding the state_dict (default: model, else state_dict, else the file)");
  cmd->add_option("--config", a->config,
                  "JSON config whose \"model\" section the weights are for (default: SPEC values)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--encoder-init", a->encoder_init,
                "Convert a torchvision ResNet-18 state dict into an encoder init (also recognised by its names)");
  cmd->callback([&global, a] { run_import(global, *a); });
}

}  // namespace rayonet::tools

// rayonet export CHECKPOINT -o OUT [--fp16]: a weights-only copy of a checkpoint for shipping:
// the state_dict and its config, without the optimiser state, optionally in fp16 (half the
// size). Every value must survive the conversion (fp16 overflows above 65504: an Error names
// the tensor), and the largest rounding change is reported.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "core/io/safetensors.hpp"
#include "core/model/checkpoint.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

namespace {

struct ExportArgs {
  std::string input, output;
  bool fp16 = false;
};

void run_export(const GlobalOptions& global, const ExportArgs& a) {
  Context ctx(global.device);
  ModelWeights weights(ctx, checkpoint_config(a.input));
  const CheckpointContents contents = load_checkpoint(ctx, a.input, weights);
  CheckpointSaveOptions o;
  o.float_dtype = a.fp16 ? DType::F16 : DType::F32;
  o.training_step = contents.training_step;
  o.metadata = contents.metadata;
  o.metadata.erase("rayonet_version");
  o.metadata.erase("training_step");
  o.metadata["exported_from"] = std::filesystem::path(a.input).filename().string();
  save_checkpoint(ctx, a.output, weights, o);

  // Read it back and compare with the source values.
  const TensorFile in = weights.to_tensor_file(ctx), out = load_safetensors(a.output);
  double worst = 0;
  std::string worst_name;
  for (const HostTensor& t : in.tensors) {
    const HostTensor* u = out.find(t.name);
    if (!u) throw Error("export: '" + a.output + "' lacks " + t.name);
    for (std::size_t i = 0; i < t.values.size(); ++i) {
      if (!std::isfinite(u->values[i]))
        throw Error("export: " + t.name + " has a value (" + std::to_string(t.values[i]) +
                    ") that fp16 cannot hold; export without --fp16");
      const double change = std::abs(u->values[i] - t.values[i]) / std::max(1e-3, static_cast<double>(std::abs(t.values[i])));
      if (change > worst) worst = change, worst_name = t.name;
    }
  }
  std::printf("%s -> %s (%s, step %lld, %.1f MB); largest relative change %.2g in %s\n", a.input.c_str(),
              a.output.c_str(), a.fp16 ? "fp16" : "fp32", static_cast<long long>(contents.training_step),
              static_cast<double>(std::filesystem::file_size(a.output)) / 1e6, worst, worst_name.c_str());
}

}  // namespace

void add_export_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd = app.add_subcommand("export", "Write a weights-only copy of a checkpoint (optionally fp16) for shipping");
  auto a = std::make_shared<ExportArgs>();
  cmd->add_option("checkpoint", a->input, "Checkpoint (.safetensors)")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->output, "Output file")->required();
  cmd->add_flag("--fp16", a->fp16, "Store floats as fp16 (BN counters stay int64)");
  cmd->callback([&global, a] { run_export(global, *a); });
}

}  // namespace rayonet::tools

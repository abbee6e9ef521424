// rayonet synth OUT_DIR [--per-category N] [--seed S] [--categories chair,mug,...]:
// procedural watertight object meshes, OUT_DIR/<category>/<NNNN>.obj, for working without
// ShapeNet (categories: core/data/synth.hpp).
#include <cstdio>

#include "core/data/synth.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

namespace {

struct SynthArgs {
  std::string output;
  data::SynthOptions options;
};

}  // namespace

void add_synth_command(CLI::App& app, const GlobalOptions&) {
  CLI::App* cmd = app.add_subcommand("synth", "Generate procedural object meshes (OBJ, one folder per category)");
  auto args = std::make_shared<SynthArgs>();
  std::string names;
  for (const std::string& c : data::synth_categories()) names += (names.empty() ? "" : ", ") + c;
  std::string primitives;
  for (const std::string& c : data::synth_primitive_categories()) primitives += (primitives.empty() ? "" : ", ") + c;
  cmd->add_option("out_dir", args->output, "Output folder")->required();
  cmd->add_option("--per-category", args->options.per_category, "Objects per category")->check(CLI::Range(1, 1000000));
  cmd->add_option("--seed", args->options.seed, "Random seed (the same seed gives the same meshes)");
  cmd->add_option("--categories", args->options.categories,
                  "Categories (default: all of " + names + "; also by name: " + primitives + ")")
      ->delimiter(',');
  cmd->callback([args] {
    const std::vector<std::string> paths = data::write_synth_dataset(args->output, args->options);
    std::printf("wrote %zu meshes to %s\n", paths.size(), args->output.c_str());
  });
}

}  // namespace rayonet::tools

// rayonet synth OUT_DIR [--per-category N] [--seed S] [--categories chair,mug,...]
//   [--prepare DATA_DIR [--views V] [--rays T] [--eval-points P] [--threads N]]:
// procedural watertight object meshes, OUT_DIR/<category>/<NNNN>.obj with their materials
// (<NNNN>.appearance.json), for working without ShapeNet (categories: core/data/synth.hpp),
// optionally prepared into a dataset right away.
#include <cstdio>

#include "core/data/synth.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

namespace {

struct SynthArgs {
  std::string output;
  data::SynthOptions options;
  std::string prepare_dir;  // when given, `rayonet prepare OUT_DIR PREPARE_DIR` follows
  data::PrepareOptions prepare;
};

}  // namespace

void add_synth_command(CLI::App& app, const GlobalOptions&) {
  CLI::App* cmd = app.add_subcommand("synth", "Generate procedural object meshes (OBJ, one folder per category)");
  auto args = std::make_shared<SynthArgs>();
  std::string names;
  for (const std::string& c : data::synth_categories()) names += (names.empty() ? "" : ", ") + c;
  std::string primitives = "shelf, mug";  // the demo model's categories not among the 13
  for (const std::string& c : data::synth_primitive_categories()) primitives += ", " + c;
  cmd->add_option("out_dir", args->output, "Output folder")->required();
  cmd->add_option("--per-category", args->options.per_category, "Objects per category")->check(CLI::Range(1, 1000000));
  cmd->add_option("--seed", args->options.seed, "Random seed (the same seed gives the same meshes)");
  cmd->add_option("--categories", args->options.categories,
                  "Categories (default: all of " + names + "; also by name: " + primitives + ")")
      ->delimiter(',');
  cmd->add_option("--prepare", args->prepare_dir,
                  "Then prepare the meshes into this dataset folder (as `rayonet prepare`, same --seed)");
  cmd->add_option("--views", args->prepare.views, "With --prepare: rendered views per object")->check(CLI::Range(1, 1000));
  cmd->add_option("--rays", args->prepare.rays, "With --prepare: rays per view")->check(CLI::Range(1, 10000000));
  cmd->add_option("--eval-points", args->prepare.eval_points, "With --prepare: evaluation points per object")
      ->check(CLI::Range(1, 100000000));
  cmd->add_option("--threads", args->prepare.threads, "With --prepare: worker threads (0: all cores)")
      ->check(CLI::Range(0, 1024));
  cmd->callback([args] {
    const std::vector<std::string> paths = data::write_synth_dataset(args->output, args->options);
    std::printf("wrote %zu meshes to %s\n", paths.size(), args->output.c_str());
    std::fflush(stdout);
    if (args->prepare_dir.empty()) return;
    data::PrepareOptions prepare = args->prepare;
    prepare.seed = args->options.seed;
    run_prepare(args->output, args->prepare_dir, prepare);
  });
}

}  // namespace rayonet::tools

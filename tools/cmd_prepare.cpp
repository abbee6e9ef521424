// rayonet prepare MESH_DIR OUT_DIR [--views 24] [--rays 5000] [--eval-points 100000] [--seed S]
//   [--threads N]: training and evaluation data from MESH_DIR/<category>/<model>.<ext>
//   (docs/DATASET_FORMAT.md). Resumable; broken meshes are named and skipped; fails only when
//   no object could be prepared.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>

#include "core/data/prepare.hpp"
#include "runtime/error.hpp"
#include "tools/commands.hpp"
#include "tools/progress.hpp"

namespace rayonet::tools {

namespace {

struct PrepareArgs {
  std::string mesh_dir, out_dir;
  data::PrepareOptions options;
};

}  // namespace

void run_prepare(const std::string& mesh_dir, const std::string& out_dir, const data::PrepareOptions& options) {
  const bool tty = isatty(fileno(stderr));
  std::unique_ptr<ProgressBar> bar;
  const auto start = std::chrono::steady_clock::now();  // the bar exists from the first result on
  const data::PrepareSummary s = data::prepare_dataset(
      mesh_dir, out_dir, options, [&](const data::ObjectResult& r, int done, int total) {
        if (!bar) bar = std::make_unique<ProgressBar>("prepare", total, start);
        if (r.status == data::ObjectResult::Status::Failed)
          std::fprintf(stderr, "%srayonet: skipping %s/%s (%s): %s\n", tty ? "\n" : "", r.category.c_str(),
                       r.model.c_str(), r.source.c_str(), r.error.c_str());
        bar->update(done);
      });
  std::printf("%d prepared, %d already done, %d failed -> %s\n", s.prepared, s.skipped, s.failed, out_dir.c_str());
  if (s.prepared + s.skipped == 0) throw Error("no object could be prepared");
}

void add_prepare_command(CLI::App& app, const GlobalOptions&) {
  CLI::App* cmd = app.add_subcommand("prepare", "Render views and compute ray occupancies and evaluation data for meshes");
  auto args = std::make_shared<PrepareArgs>();
  data::PrepareOptions& o = args->options;
  cmd->add_option("mesh_dir", args->mesh_dir, "Meshes as <category>/<model>.obj|off|ply|stl")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("out_dir", args->out_dir, "Output folder")->required();
  cmd->add_option("--views", o.views, "Rendered views per object")->check(CLI::Range(1, 1000));
  cmd->add_option("--rays", o.rays, "Rays per view (128 occupancies each)")->check(CLI::Range(1, 10000000));
  cmd->add_option("--eval-points", o.eval_points, "Uniform evaluation points, and surface points, per object")
      ->check(CLI::Range(1, 100000000));
  cmd->add_option("--seed", o.seed, "Random seed (viewpoints, rays, points, splits)");
  cmd->add_option("--threads", o.threads, "Worker threads (0: all cores)")->check(CLI::Range(0, 1024));
  cmd->callback([args] { run_prepare(args->mesh_dir, args->out_dir, args->options); });
}

}  // namespace rayonet::tools

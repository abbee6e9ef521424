// rayonet prepare MESH_DIR OUT_DIR [--views 24] [--rays 5000] [--eval-points 100000] [--seed S]
//   [--threads N]: training and evaluation data from MESH_DIR/<category>/<model>.<ext>
//   (docs/DATASET_FORMAT.md). Resumable; broken meshes are named and skipped; fails only when
//   no object could be prepared.
// rayonet prepare --onet ONET_DIR --meshes SHAPENET_V1_DIR OUT_DIR [--renderings R2N2_DIR]
//   [--rays 5000] [--seed S] [--threads N]: the same format from ONet's preprocessed ShapeNet
//   (core/data/shapenet): its images, cameras, points and point clouds, and ray occupancies
//   computed from the ShapeNet meshes.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "core/data/prepare.hpp"
#include "core/data/shapenet.hpp"
#include "runtime/error.hpp"
#include "tools/commands.hpp"
#include "tools/progress.hpp"

namespace rayonet::tools {

namespace {

struct PrepareArgs {
  std::string mesh_dir, out_dir;
  data::PrepareOptions options;
  std::string onet;  // --onet: the ONet layout instead of MESH_DIR
  data::OnetPrepareOptions onet_options;
};

// The progress bar and the failure report of both forms of prepare.
template <class Run>
void run_with_report(const std::string& out_dir, Run run) {
  const bool tty = isatty(fileno(stderr));
  std::unique_ptr<ProgressBar> bar;
  const auto start = std::chrono::steady_clock::now();  // the bar exists from the first result on
  const data::PrepareSummary s = run([&](const data::ObjectResult& r, int done, int total) {
    if (!bar) bar = std::make_unique<ProgressBar>("prepare", total, start);
    if (r.status == data::ObjectResult::Status::Failed)
      std::fprintf(stderr, "%srayonet: skipping %s/%s (%s): %s\n", tty ? "\n" : "", r.category.c_str(),
                   r.model.c_str(), r.source.c_str(), r.error.c_str());
    bar->update(done);
  });
  std::printf("%d prepared, %d already done, %d failed -> %s\n", s.prepared, s.skipped, s.failed, out_dir.c_str());
  if (s.prepared + s.skipped == 0) throw Error("no object could be prepared");
}

void run_prepare_onet(PrepareArgs& a) {
  // With --onet the one positional is OUT_DIR.
  const std::string out_dir = a.out_dir.empty() ? a.mesh_dir : a.out_dir;
  if (out_dir.empty() || (!a.out_dir.empty() && !a.mesh_dir.empty()))
    throw Error("prepare --onet ONET_DIR --meshes SHAPENET_V1_DIR OUT_DIR takes one folder, the output");
  if (a.onet_options.meshes.empty()) throw Error("prepare --onet needs --meshes SHAPENET_V1_DIR (the ShapeNet v1 models)");
  a.onet_options.rays = a.options.rays;
  a.onet_options.seed = a.options.seed;
  a.onet_options.threads = a.options.threads;
  run_with_report(out_dir, [&](const auto& on_result) {
    return data::prepare_onet_dataset(a.onet, out_dir, a.onet_options, on_result);
  });
}

}  // namespace

void run_prepare(const std::string& mesh_dir, const std::string& out_dir, const data::PrepareOptions& options) {
  run_with_report(out_dir, [&](const auto& on_result) {
    return data::prepare_dataset(mesh_dir, out_dir, options, on_result);
  });
}

void add_prepare_command(CLI::App& app, const GlobalOptions&) {
  CLI::App* cmd = app.add_subcommand("prepare", "Render views and compute ray occupancies and evaluation data for meshes");
  auto args = std::make_shared<PrepareArgs>();
  data::PrepareOptions& o = args->options;
  cmd->add_option("mesh_dir", args->mesh_dir, "Meshes as <category>/<model>.obj|off|ply|stl (with --onet: the output folder)");
  cmd->add_option("out_dir", args->out_dir, "Output folder");
  cmd->add_option("--onet", args->onet, "ONet's preprocessed ShapeNet (<synset>/<model>/img_choy2016, points.npz, pointcloud.npz, <split>.lst)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--meshes", args->onet_options.meshes, "With --onet: ShapeNet v1 (<synset>/<model>/model.obj)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--renderings", args->onet_options.renderings,
                  "With --onet: images and cameras from 3D-R2N2's ShapeNetRendering (<synset>/<model>/rendering/) instead of img_choy2016")
      ->check(CLI::ExistingDirectory);
  CLI::Option* views = cmd->add_option("--views", o.views, "Rendered views per object (not with --onet: its cameras)")
                           ->check(CLI::Range(1, 1000));
  cmd->add_option("--rays", o.rays, "Rays per view (128 occupancies each)")->check(CLI::Range(1, 10000000));
  CLI::Option* eval_points =
      cmd->add_option("--eval-points", o.eval_points,
                      "Uniform evaluation points, and surface points, per object (not with --onet: its files')")
          ->check(CLI::Range(1, 100000000));
  cmd->add_option("--seed", o.seed, "Random seed (viewpoints, rays, points, splits)");
  cmd->add_option("--threads", o.threads, "Worker threads (0: all cores)")->check(CLI::Range(0, 1024));
  cmd->callback([args, views, eval_points] {
    if (!args->onet.empty() && (views->count() || eval_points->count()))
      throw Error("prepare --onet takes the views from the cameras and the evaluation points from points.npz and "
                  "pointcloud.npz: --views and --eval-points do not apply");
    if (!args->onet.empty()) return run_prepare_onet(*args);
    if (!args->onet_options.meshes.empty() || !args->onet_options.renderings.empty())
      throw Error("--meshes and --renderings go with --onet");
    if (args->mesh_dir.empty() || args->out_dir.empty()) throw Error("prepare needs MESH_DIR and OUT_DIR (or --onet)");
    if (!std::filesystem::is_directory(args->mesh_dir)) throw Error("prepare: '" + args->mesh_dir + "' is not a folder");
    run_prepare(args->mesh_dir, args->out_dir, args->options);
  });
}

}  // namespace rayonet::tools

// rayonet: the command line entry point. Subcommands live in cmd_*.cpp.
#include <cstdio>
#include <exception>

#include "rayonet/version.hpp"
#include "runtime/error.hpp"
#include "tools/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"rayonet: Ray-ONet single-image 3D reconstruction on any OpenCL device", "rayonet"};
  app.set_version_flag("--version", std::string("rayonet ") + RAYONET_VERSION);
  app.require_subcommand(1);

  rayonet::tools::GlobalOptions global;
  app.add_option("--device", global.device,
                 "OpenCL device: an index from `rayonet devices`, cpu, gpu, or part of its name "
                 "(default: $RAYONET_DEVICE, else the first GPU, else the first CPU)");

  rayonet::tools::add_devices_command(app, global);
  rayonet::tools::add_selftest_command(app, global);
  rayonet::tools::add_info_command(app, global);
  rayonet::tools::add_reconstruct_command(app, global);
  rayonet::tools::add_synth_command(app, global);
  rayonet::tools::add_prepare_command(app, global);
  rayonet::tools::add_train_command(app, global);
  rayonet::tools::add_export_command(app, global);
  rayonet::tools::add_import_command(app, global);
  rayonet::tools::add_plot_command(app, global);
  rayonet::tools::add_eval_command(app, global);
  rayonet::tools::add_bench_command(app, global);
  rayonet::tools::add_tune_command(app, global);
  rayonet::tools::add_build_worker_command(app);
  rayonet::tools::use_this_tool_as_build_worker();
  for (CLI::App* sub : app.get_subcommands({})) sub->fallthrough();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const rayonet::Error& e) {
    std::fprintf(stderr, "rayonet: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rayonet: unexpected error: %s\n", e.what());
    return 2;
  }
  return 0;
}

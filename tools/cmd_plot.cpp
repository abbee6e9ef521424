// rayonet plot RUN_DIR [-o PNG]: redraws a training run's curves (loss, validation IoU) from
// its log.jsonl, e.g. while it runs elsewhere or after a newer rayonet changed the drawing.
#include <cstdio>
#include <filesystem>

#include "core/train/metrics_log.hpp"
#include "core/train/plot.hpp"
#include "runtime/error.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

void add_plot_command(CLI::App& app, const GlobalOptions&) {
  CLI::App* cmd = app.add_subcommand("plot", "Redraw a training run's curves PNG from its log");
  auto run = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  cmd->add_option("run_dir", *run, "Training run folder (with log.jsonl)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("-o,--output", *out, "PNG to write (default: RUN_DIR/curves.png)");
  cmd->callback([run, out] {
    const std::string log = (std::filesystem::path(*run) / "log.jsonl").string();
    if (!std::filesystem::exists(log)) throw Error("'" + log + "' does not exist");
    const std::string png = out->empty() ? (std::filesystem::path(*run) / "curves.png").string() : *out;
    const auto records = MetricsLog(log).read();
    plot_training_curves(records, png);
    std::printf("%zu records -> %s\n", records.size(), png.c_str());
  });
}

}  // namespace rayonet::tools

// Each subcommand of the `rayonet` tool registers itself on the app through one of these.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "core/data/prepare.hpp"

namespace rayonet::tools {

// Options every subcommand shares; filled by CLI11 before a subcommand runs.
struct GlobalOptions {
  std::string device;  // selector; empty means RAYONET_DEVICE or the default device
};

void add_devices_command(CLI::App& app, const GlobalOptions& global);
void add_selftest_command(CLI::App& app, const GlobalOptions& global);
void add_bench_command(CLI::App& app, const GlobalOptions& global);
// `bench model`, registered on the bench subcommand by add_bench_command.
void add_bench_model_command(CLI::App& bench, const GlobalOptions& global);
// `bench reconstruct`, likewise.
void add_bench_reconstruct_command(CLI::App& bench, const GlobalOptions& global);
void add_info_command(CLI::App& app, const GlobalOptions& global);
void add_reconstruct_command(CLI::App& app, const GlobalOptions& global);
void add_synth_command(CLI::App& app, const GlobalOptions& global);
void add_prepare_command(CLI::App& app, const GlobalOptions& global);
// `rayonet prepare` with its progress bar and failure report; `synth --prepare` runs it too.
void run_prepare(const std::string& mesh_dir, const std::string& out_dir, const data::PrepareOptions& options);

void add_train_command(CLI::App& app, const GlobalOptions& global);
void add_export_command(CLI::App& app, const GlobalOptions& global);
void add_import_command(CLI::App& app, const GlobalOptions& global);
void add_plot_command(CLI::App& app, const GlobalOptions& global);
void add_eval_command(CLI::App& app, const GlobalOptions& global);
void add_tune_command(CLI::App& app, const GlobalOptions& global);
// The hidden `build-worker` subcommand, and naming this executable as the worker command.
void add_build_worker_command(CLI::App& app);
void use_this_tool_as_build_worker();

}  // namespace rayonet::tools

// rayonet tune [--quick] [--json]: times candidate kernel parameters of each tunable kernel
// family on the model's shapes on the selected device, and writes the fastest that agree with
// the default kernels to the device's tuning file, which later runs on the device load.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>

#include "core/tune/model_families.hpp"
#include "core/tune/tuner.hpp"
#include "runtime/context.hpp"
#include "runtime/tuning_file.hpp"
#include "tools/commands.hpp"

namespace rayonet::tools {

namespace {

void print_table(const tune::TuneResult& result) {
  for (const tune::FamilyResult& f : result.families) {
    std::printf("%s (time: the sum of per-case medians over", f.family.c_str());
    for (std::size_t k = 0; k < f.cases.size(); ++k) std::printf("%s %s", k ? "," : "", f.cases[k].c_str());
    std::printf(")\n");
    for (std::size_t i = 0; i < f.candidates.size(); ++i) {
      const tune::CandidateResult& c = f.candidates[i];
      const char* mark = i == f.winner ? "*" : " ";
      if (c.accepted)
        std::printf("  %s %-44s %10.2f ms  %5.2fx\n", mark, c.candidate.name.c_str(), c.ms,
                    c.ms > 0 ? f.candidates[0].ms / c.ms : 0.0);
      else
        std::printf("  %s %-44s %s\n", mark, c.candidate.name.c_str(), c.rejection.c_str());
    }
  }
  std::printf("* = chosen (a candidate must be %.0f%% faster than the default to replace it); x = default / candidate\n",
              100 * tune::TuneOptions{}.min_gain);
}

}  // namespace

void add_tune_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd = app.add_subcommand(
      "tune", "Time kernel parameters on the model's shapes on the device and save the fastest as its tuning file");
  auto quick = std::make_shared<bool>(false);
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--quick", *quick, "Fewer, smaller cases, fewer candidates and repeats (under 2 minutes on a CPU)");
  cmd->add_flag("--json", *json, "Print the results as JSON instead of a table");
  cmd->callback([&global, quick, json] {
    Context ctx(global.device);
    // Tuning starts from the built-in (or forced) profile, not from an earlier tuning file.
    ctx.set_profile(untuned_profile(ctx.device()));
    if (const char* forced = std::getenv("RAYONET_DEVICE_PROFILE"); forced && *forced)
      std::fprintf(stderr,
                   "rayonet tune: RAYONET_DEVICE_PROFILE=%s is set: tuning starts from it, and while it is set it "
                   "is used instead of the tuning file\n",
                   forced);
    std::fprintf(stderr, "rayonet tune: [%d] %s (driver %s), profile %s, %s run\n", ctx.device().index,
                 ctx.device().name.c_str(), ctx.device().driver_version.c_str(), ctx.profile().device_class.c_str(),
                 *quick ? "quick" : "full");
    tune::TuneOptions options;
    options.repeats = *quick ? 3 : 5;
    options.progress = stderr;
    const tune::TuneResult result = tune::tune(ctx, tune::model_families(ctx, *quick), options);
    nlohmann::json results = tune::results_json(result);
    results["quick"] = *quick;
    results["repeats"] = options.repeats;
    const std::string path = write_tuning_file(ctx.device(), result.profile, results);
    if (*json) {
      nlohmann::json parameters = nlohmann::json::object();
      for (const auto& [name, value] : result.profile.parameters()) parameters[name] = value;
      const nlohmann::json out = {{"device", ctx.device().name},   {"driver_version", ctx.device().driver_version},
                                  {"tuning_file", path},           {"class", result.profile.device_class},
                                  {"parameters", parameters},      {"results", results}};
      std::cout << out.dump(2) << "\n";
      return;
    }
    print_table(result);
    std::printf("tuning file: %s\n", path.c_str());
  });
}

}  // namespace rayonet::tools

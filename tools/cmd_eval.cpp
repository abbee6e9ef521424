// rayonet eval --data DIR --model M [--split test] [--view 0] [--resolution S] [--threshold T]
//   [--json FILE] [--csv FILE] [--limit N]: the ONet evaluation protocol (SPEC.md section 4)
//   over the objects of DIR/<category>/<split>.lst of a prepared dataset.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/eval/summary.hpp"
#include "core/io/atomic_file.hpp"
#include "core/model/checkpoint.hpp"
#include "tools/commands.hpp"
#include "tools/progress.hpp"

namespace rayonet::tools {

namespace {

struct EvalArgs {
  std::string data, split = "test", model, json, csv;
  int limit = 0;  // objects per category; 0: all
  EvalOptions options;
};

// The objects of the split (core/data/dataset), at most limit per category.
std::vector<ObjectRecord> list_objects(const EvalArgs& args) {
  std::vector<ObjectRecord> records;
  std::map<std::string, int> taken;  // per category
  for (const data::DatasetObject& o : data::list_split(args.data, args.split)) {
    if (args.limit > 0 && ++taken[o.category] > args.limit) continue;
    records.emplace_back();
    records.back().object = o;
  }
  return records;
}

nlohmann::json metrics_json(const Metrics& m) {
  nlohmann::json j;
  for (const MetricField& f : metric_fields()) j[f.name] = m.*f.member;
  j["chamfer_l1_x10"] = m.chamfer_l1_x10();
  return j;
}

nlohmann::json summary_json(const CategorySummary& c) {
  return {{"objects", c.objects}, {"evaluated", c.evaluated()}, {"failed", c.failed}, {"empty", c.empty},
          {"metrics", metrics_json(c.mean)}};
}

std::string status(const ObjectRecord& r) { return r.failed ? "failed" : r.evaluation.metrics.empty ? "empty" : "ok"; }

void write_json(const std::string& path, const EvalArgs& args, const std::vector<ObjectRecord>& records,
                const EvalSummary& s) {
  const ReconstructOptions& ro = args.options.reconstruct;
  nlohmann::json j = {{"data", args.data},
                      {"split", args.split},
                      {"model", args.model},
                      {"view", args.options.view},
                      {"resolution", ro.resolution},
                      {"grid", ro.grid_size},
                      {"threshold", ro.threshold},
                      {"surface_samples", args.options.metrics.surface_samples},
                      {"fscore_tau", args.options.metrics.fscore_tau},
                      {"mean", summary_json(s.overall)}};
  j["mean"]["categories"] = s.averaged_categories;
  j["categories"] = nlohmann::json::object();
  for (const CategorySummary& c : s.categories) j["categories"][c.category] = summary_json(c);
  j["objects"] = nlohmann::json::array();
  for (const ObjectRecord& r : records) {
    nlohmann::json o = {{"category", r.object.category},
                        {"model", r.object.model},
                        {"status", status(r)},
                        {"seconds", r.seconds}};
    if (r.failed) {
      o["error"] = r.error;
    } else {
      o["metrics"] = metrics_json(r.evaluation.metrics);
      o["vertices"] = r.evaluation.vertices;
      o["faces"] = r.evaluation.faces;
      o["network_ms"] = r.evaluation.network_ms;
      o["meshing_ms"] = r.evaluation.meshing_ms;
      o["metrics_ms"] = r.evaluation.metrics_ms;
    }
    j["objects"].push_back(o);
  }
  write_file_atomically(path, [&](std::ostream& out) { out << j.dump(2) << "\n"; });
}

// RFC 4180: quoted when it holds a comma, quote or line break; quotes doubled.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

// One row per object; failed objects have empty metric cells and their error.
void write_csv(const std::string& path, const std::vector<ObjectRecord>& records) {
  write_file_atomically(path, [&](std::ostream& out) {
    out << "category,model,status";
    for (const MetricField& f : metric_fields()) out << "," << f.name;
    out << ",chamfer_l1_x10,vertices,faces,seconds,error\n";
    char number[32];
    for (const ObjectRecord& r : records) {
      out << csv_field(r.object.category) << "," << csv_field(r.object.model) << "," << status(r);
      const Metrics& m = r.evaluation.metrics;
      for (const MetricField& f : metric_fields()) {
        std::snprintf(number, sizeof number, "%.9g", m.*f.member);
        out << "," << (r.failed ? "" : number);
      }
      std::snprintf(number, sizeof number, "%.9g", m.chamfer_l1_x10());
      out << "," << (r.failed ? "" : number);
      if (r.failed)
        out << ",,";
      else
        out << "," << r.evaluation.vertices << "," << r.evaluation.faces;
      std::snprintf(number, sizeof number, "%.3f", r.seconds);
      out << "," << number << "," << csv_field(r.error) << "\n";
    }
  });
}

void print_row(const CategorySummary& c) {
  const Metrics& m = c.mean;
  if (c.evaluated() == 0) {
    std::printf("%-16s %7d %6d %5d %7s %9s %7s %7s\n", c.category.c_str(), c.objects, c.failed, c.empty, "-", "-", "-",
                "-");
    return;
  }
  std::printf("%-16s %7d %6d %5d %7.4f %9.4f %7.4f %7.4f\n", c.category.c_str(), c.objects, c.failed, c.empty, m.iou,
              m.chamfer_l1_x10(), m.normal_consistency, m.fscore);
}

void print_table(const EvalSummary& s) {
  std::printf("%-16s %7s %6s %5s %7s %9s %7s %7s\n", "category", "objects", "failed", "empty", "IoU", "CD-L1x10",
              "NC", "F@0.01");
  for (const CategorySummary& c : s.categories) print_row(c);
  CategorySummary mean = s.overall;
  mean.category = "mean (" + std::to_string(s.averaged_categories) + " cat.)";
  print_row(mean);
}

void run_eval(const GlobalOptions& global, const EvalArgs& args) {
  std::vector<ObjectRecord> records = list_objects(args);
  Context ctx(global.device);
  RayONet net(ctx, checkpoint_config(args.model));
  load_checkpoint(ctx, args.model, net.weights());
  std::fprintf(stderr, "model %s on %s\n", args.model.c_str(), ctx.device().name.c_str());
  std::fprintf(stderr, "evaluating %zu objects of '%s' (split %s, view %d, resolution %d)\n", records.size(),
               args.data.c_str(), args.split.c_str(), args.options.view, args.options.reconstruct.resolution);

  const bool tty = isatty(fileno(stderr));
  ProgressBar bar("eval", static_cast<std::int64_t>(records.size()));
  for (std::size_t i = 0; i < records.size(); ++i) {
    ObjectRecord& r = records[i];
    const auto start = std::chrono::steady_clock::now();
    try {
      r.evaluation = evaluate_object(ctx, net, r.object, args.options);
    } catch (const Error& e) {
      r.failed = true;
      r.error = e.what();
      std::fprintf(stderr, "%srayonet: error: %s/%s: %s\n", tty ? "\n" : "", r.object.category.c_str(),
                   r.object.model.c_str(), e.what());
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    bar.update(static_cast<std::int64_t>(i + 1));
  }

  const EvalSummary s = summarize(records);
  print_table(s);
  if (!args.json.empty()) write_json(args.json, args, records, s);
  if (!args.csv.empty()) write_csv(args.csv, records);
  std::fflush(stdout);  // the table before the error below when both go to one log
  if (s.overall.failed)
    throw Error(std::to_string(s.overall.failed) + " of " + std::to_string(s.overall.objects) +
                " objects failed (reported above; not in the means)");
}

}  // namespace

void add_eval_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd = app.add_subcommand("eval", "Evaluate a model on a prepared dataset (IoU, Chamfer-L1, normal consistency, F-score)");
  auto args = std::make_shared<EvalArgs>();
  EvalOptions& o = args->options;
  cmd->add_option("--data", args->data, "Prepared dataset (rayonet prepare's OUT_DIR)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--model", args->model, "Model checkpoint (.safetensors)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--split", args->split, "Split list to evaluate: <category>/<split>.lst");
  cmd->add_option("--view", o.view, "View whose image is reconstructed")->check(CLI::Range(0, 999));
  cmd->add_option("--resolution", o.reconstruct.resolution, "S: S x S rays")->check(CLI::Range(2, 1024));
  cmd->add_option("--grid", o.reconstruct.grid_size, "Regular grid size for marching cubes")->check(CLI::Range(2, 1024));
  cmd->add_option("--threshold", o.reconstruct.threshold, "Occupancy probability threshold")->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--surface-samples", o.metrics.surface_samples, "Points sampled on each predicted mesh")
      ->check(CLI::Range(1, 100000000));
  cmd->add_option("--seed", o.metrics.seed, "Seed of the predicted-surface samples");
  cmd->add_option("--limit", args->limit, "At most N objects per category (0: all)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--json", args->json, "Write per-object, per-category and mean results as JSON");
  cmd->add_option("--csv", args->csv, "Write one row per object as CSV");
  cmd->callback([&global, args] { run_eval(global, *args); });
}

}  // namespace rayonet::tools

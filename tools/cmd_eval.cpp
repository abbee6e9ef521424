// rayonet eval --data DIR | --onet ONET_DIR [--model M] [--split test] [--view 0] [--resolution S]
//   [--threshold T] [--json FILE] [--csv FILE] [--limit N] [--baseline extrude|extrude-per-ray]: the ONet
//   evaluation protocol (SPEC.md section 4) over the objects of DIR/<category>/<split>.lst of a
//   prepared dataset, or of ONet's preprocessed ShapeNet directly (points.npz, pointcloud.npz,
//   img_choy2016). Categories in the papers' order (core/data/shapenet), named. With
//   --baseline (prepared data only) every object is also scored as an oracle-depth extrusion
//   of its silhouette (core/eval/extrusion_baseline.hpp says which is which), reported beside
//   the model.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/data/shapenet.hpp"
#include "core/eval/extrusion_baseline.hpp"
#include "core/eval/summary.hpp"
#include "core/io/atomic_file.hpp"
#include "core/model/checkpoint.hpp"
#include "rayonet/rayonet.hpp"
#include "tools/commands.hpp"
#include "tools/progress.hpp"

namespace rayonet::tools {

namespace {

struct EvalArgs {
  std::string data, onet, split = "test", model, json, csv;
  std::string baseline;  // "", "extrude" or "extrude-per-ray"
  int limit = 0;  // objects per category; 0: all
  EvalOptions options;
};

ObjectRecord failed_record(const data::DatasetObject& object, const std::string& error) {
  ObjectRecord r;
  r.object = object;
  r.failed = true;
  r.error = error;
  return r;
}

// The objects of the split (a prepared dataset, or the ONet layout), at most limit per
// category, in the papers' category order. Listed objects that are unfinished (no `done`) or
// absent come back failed, with the reason, to be reported and left out of the means.
std::vector<ObjectRecord> list_objects(const EvalArgs& args) {
  std::vector<ObjectRecord> records;
  if (args.onet.empty()) {
    std::vector<data::DatasetObject> incomplete;
    for (const data::DatasetObject& o : data::list_split(args.data, args.split, {}, &incomplete)) {
      records.emplace_back();
      records.back().object = o;
    }
    for (const data::DatasetObject& o : incomplete)
      records.push_back(failed_record(o, "listed in " + o.category + "/" + args.split + ".lst but '" + o.dir +
                                             "/done' is missing (unfinished or deleted; run prepare again)"));
  } else {
    const data::OnetSplit split = data::list_onet_split(args.onet, args.split);
    for (const data::OnetModel& m : split.models) {
      records.emplace_back();
      records.back().object = {m.category, m.model, m.dir};
    }
    for (const data::OnetModel& m : split.missing)
      records.push_back(failed_record({m.category, m.model, m.dir}, "listed in " + m.category + "/" + args.split +
                                                                        ".lst but its folder '" + m.dir + "' is missing"));
  }
  // Stable: list order within a category.
  std::stable_sort(records.begin(), records.end(), [](const ObjectRecord& a, const ObjectRecord& b) {
    const int ra = data::shapenet_category_rank(a.object.category), rb = data::shapenet_category_rank(b.object.category);
    return ra != rb ? ra < rb : a.object.category < b.object.category;
  });
  std::vector<ObjectRecord> kept;
  std::map<std::string, int> taken;  // per category
  for (ObjectRecord& r : records)
    if (args.limit <= 0 || ++taken[r.object.category] <= args.limit) kept.push_back(std::move(r));
  return kept;
}

// One ONet model: its view's image and camera from img_choy2016, the ground truth from
// points.npz and pointcloud.npz (normalised frame: the mesh goes through world_mat, then loc
// and scale, as the reference's fix_Rt_camera).
ObjectEvaluation evaluate_onet_object(Context& ctx, InferenceNetwork& net, const data::DatasetObject& object,
                                      const EvalOptions& options) {
  const data::OnetModel m{object.category, object.model, object.dir};
  const data::EvalGroundTruth truth = data::load_onet_ground_truth(m);
  const std::vector<Camera> cameras = data::load_onet_cameras(m);
  if (options.view < 0 || static_cast<std::size_t>(options.view) >= cameras.size())
    throw Error("'" + object.dir + "/img_choy2016/cameras.npz' has " + std::to_string(cameras.size()) +
                " views, no view " + std::to_string(options.view));
  return evaluate_view(ctx, net, data::onet_image_path(m, options.view),
                       Camera::shapenet(cameras[static_cast<std::size_t>(options.view)].R,
                                        cameras[static_cast<std::size_t>(options.view)].t),
                       truth, options);
}

nlohmann::json metrics_json(const Metrics& m) {
  nlohmann::json j;
  for (const MetricField& f : metric_fields()) j[f.name] = m.*f.member;
  j["chamfer_l1_x10"] = m.chamfer_l1_x10();
  return j;
}

nlohmann::json summary_json(const CategorySummary& c, const std::string& name = "") {
  return {{"name", name.empty() ? c.category : name}, {"objects", c.objects}, {"evaluated", c.evaluated()}, {"failed", c.failed}, {"empty", c.empty},
          {"metrics", metrics_json(c.mean)}};
}

std::string status(const ObjectRecord& r) { return r.failed ? "failed" : r.evaluation.metrics.empty ? "empty" : "ok"; }

// baseline_records: empty, or one per record (same order) for the baseline.
void write_json(const std::string& path, const EvalArgs& args, const std::vector<ObjectRecord>& records,
                const EvalSummary& s, const std::vector<ObjectRecord>& baseline_records, const EvalSummary& bs,
                const std::map<std::string, std::string>& metadata) {
  const ReconstructOptions& ro = args.options.reconstruct;
  nlohmann::json j = {{"data", args.onet.empty() ? args.data : args.onet},
                      {"layout", args.onet.empty() ? "prepared" : "onet"},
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
  for (const CategorySummary& c : s.categories)
    j["categories"][c.category] = summary_json(c, data::shapenet_category_name(c.category, metadata));
  if (!baseline_records.empty()) {
    j["baseline"] = {{"name", args.baseline}, {"mean", summary_json(bs.overall)}};
    j["baseline"]["mean"]["categories"] = bs.averaged_categories;
    j["baseline"]["categories"] = nlohmann::json::object();
    for (const CategorySummary& c : bs.categories)
      j["baseline"]["categories"][c.category] = summary_json(c, data::shapenet_category_name(c.category, metadata));
  }
  j["category_order"] = nlohmann::json::array();
  for (const CategorySummary& c : s.categories) j["category_order"].push_back(c.category);
  j["objects"] = nlohmann::json::array();
  for (std::size_t i = 0; i < records.size(); ++i) {
    const ObjectRecord& r = records[i];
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
    if (!baseline_records.empty()) {
      const ObjectRecord& b = baseline_records[i];
      o["baseline"] = {{"status", status(b)}};
      if (b.failed)
        o["baseline"]["error"] = b.error;
      else
        o["baseline"]["metrics"] = metrics_json(b.evaluation.metrics);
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

void print_scores(const CategorySummary& c) {
  const Metrics& m = c.mean;
  if (c.evaluated() == 0)
    std::printf(" %7s %9s %7s %7s", "-", "-", "-", "-");
  else
    std::printf(" %7.4f %9.4f %7.4f %7.4f", m.iou, m.chamfer_l1_x10(), m.normal_consistency, m.fscore);
}

// The model's row, and the baseline's scores beside it when there is one.
void print_row(const std::string& name, const CategorySummary& c, const CategorySummary* baseline) {
  std::printf("%-16s %7d %6d %5d", name.c_str(), c.objects, c.failed, c.empty);
  print_scores(c);
  if (baseline) {
    std::printf(" |%6d %5d", baseline->failed, baseline->empty);
    print_scores(*baseline);
  }
  std::printf("\n");
}

void print_table(const EvalSummary& s, const EvalSummary* baseline, const std::string& baseline_name,
                 const std::map<std::string, std::string>& metadata) {
  if (baseline)
    std::printf("%-16s %7s %6s %5s %33s | %-47s\n", "", "", "", "", "model", ("baseline (" + baseline_name + ")").c_str());
  std::printf("%-16s %7s %6s %5s %7s %9s %7s %7s", "category", "objects", "failed", "empty", "IoU", "CD-L1x10", "NC",
              "F@0.01");
  if (baseline)
    std::printf(" |%6s %5s %7s %9s %7s %7s", "failed", "empty", "IoU", "CD-L1x10", "NC", "F@0.01");
  std::printf("\n");
  for (std::size_t i = 0; i < s.categories.size(); ++i)
    print_row(data::shapenet_category_name(s.categories[i].category, metadata), s.categories[i],
              baseline ? &baseline->categories[i] : nullptr);
  print_row("mean (" + std::to_string(s.averaged_categories) + " cat.)", s.overall, baseline ? &baseline->overall : nullptr);
}

void run_eval(const GlobalOptions& global, EvalArgs args) {
  if (args.model.empty()) args.model = default_model_path();
  std::vector<ObjectRecord> records = list_objects(args);
  Context ctx(global.device);
  RayONet net(ctx, checkpoint_config(args.model), Gradients::None);
  load_checkpoint(ctx, args.model, net.weights());
  InferenceNetwork inference(ctx, net);
  std::fprintf(stderr, "model %s on %s\n", args.model.c_str(), ctx.device().name.c_str());
  const bool onet = !args.onet.empty();
  std::map<std::string, std::string> metadata;
  if (onet) {
    try {
      metadata = data::read_onet_metadata(args.onet);
    } catch (const Error& e) {
      std::fprintf(stderr, "rayonet: warning: %s (categories shown by id)\n", e.what());
    }
  }
  std::fprintf(stderr, "evaluating %zu objects of '%s' (%s, split %s, view %d, resolution %d)\n", records.size(),
               (onet ? args.onet : args.data).c_str(), onet ? "ONet layout" : "prepared", args.split.c_str(),
               args.options.view, args.options.reconstruct.resolution);

  const bool tty = isatty(fileno(stderr));
  std::vector<ObjectRecord> baseline_records;
  FrustumDepths depths;
  depths.d_min = net.config().depth_min;
  depths.d_max = net.config().depth_max;
  ProgressBar bar("eval", static_cast<std::int64_t>(records.size()));
  for (std::size_t i = 0; i < records.size(); ++i) {
    ObjectRecord& r = records[i];
    const std::string listing_error = r.failed ? r.error : "";  // listed but absent or unfinished
    const auto start = std::chrono::steady_clock::now();
    try {
      if (r.failed) throw Error(r.error);  // listed but absent or unfinished
      r.evaluation = onet ? evaluate_onet_object(ctx, inference, r.object, args.options)
                          : evaluate_object(ctx, inference, r.object, args.options);
    } catch (const std::exception& e) {  // rayonet's Errors, and filesystem errors on a bad tree
      r.failed = true;
      r.error = e.what();
      std::fprintf(stderr, "%srayonet: error: %s/%s: %s\n", tty ? "\n" : "", r.object.category.c_str(),
                   r.object.model.c_str(), e.what());
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!args.baseline.empty()) {
      ObjectRecord& b = baseline_records.emplace_back();
      b.object = r.object;
      const auto baseline_start = std::chrono::steady_clock::now();
      try {
        if (!listing_error.empty()) throw Error(listing_error);
        b.evaluation = evaluate_extrusion(r.object, args.options, static_cast<int>(net.config().samples), depths,
                                          args.baseline == "extrude" ? ExtrusionDepth::object : ExtrusionDepth::per_ray);
      } catch (const std::exception& e) {
        b.failed = true;
        b.error = e.what();
        std::fprintf(stderr, "%srayonet: error: baseline: %s/%s: %s\n", tty ? "\n" : "", r.object.category.c_str(),
                     r.object.model.c_str(), e.what());
      }
      b.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - baseline_start).count();
    }
    bar.update(static_cast<std::int64_t>(i + 1));
  }

  const EvalSummary s = summarize(records);
  const EvalSummary bs = summarize(baseline_records);
  print_table(s, args.baseline.empty() ? nullptr : &bs, args.baseline, metadata);
  if (!args.json.empty()) write_json(args.json, args, records, s, baseline_records, bs, metadata);
  if (!args.csv.empty()) write_csv(args.csv, records);
  std::fflush(stdout);  // the table before the error below when both go to one log
  if (s.overall.failed)
    throw Error(std::to_string(s.overall.failed) + " of " + std::to_string(s.overall.objects) +
                " objects failed (reported above; not in the means)");
  if (bs.overall.failed)
    throw Error("the baseline failed on " + std::to_string(bs.overall.failed) + " of " +
                std::to_string(bs.overall.objects) + " objects (reported above; not in its means)");
}

}  // namespace

void add_eval_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd = app.add_subcommand("eval", "Evaluate a model on a prepared dataset (IoU, Chamfer-L1, normal consistency, F-score)");
  auto args = std::make_shared<EvalArgs>();
  EvalOptions& o = args->options;
  auto* data_option = cmd->add_option("--data", args->data, "Prepared dataset (rayonet prepare's OUT_DIR)")->check(CLI::ExistingDirectory);
  auto* onet_option = cmd->add_option("--onet", args->onet, "ONet's preprocessed ShapeNet, evaluated directly (points.npz, pointcloud.npz, img_choy2016)")
      ->check(CLI::ExistingDirectory);
  data_option->excludes(onet_option);
  onet_option->excludes(data_option);
  cmd->add_option("--model", args->model, "Model checkpoint (.safetensors; default: the bundled model)")->check(CLI::ExistingFile);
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
  cmd->add_option("--baseline", args->baseline,
                  "Also score a baseline on the same objects and points, side by side, the view's silhouette "
                  "extruded between true depths: extrude = the object's nearest and farthest depth (knows "
                  "nothing of the shape in depth), extrude-per-ray = each ray's own (knows front and back "
                  "surfaces)")
      ->check(CLI::IsMember({"extrude", "extrude-per-ray"}));
  cmd->callback([&global, args] {
    if (args->data.empty() && args->onet.empty()) throw Error("eval needs --data PREPARED_DIR or --onet ONET_DIR");
    if (!args->baseline.empty() && !args->onet.empty())
      throw Error("--baseline needs --data: a prepared dataset whose meta.json names each object's mesh");
    run_eval(global, *args);
  });
}

}  // namespace rayonet::tools

#include "core/train/train_config.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/io/json_field.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

// Every key of the "train" section with its member, in the one list that options_to_json,
// options_from_json and the check for unknown keys read.
template <class Options, class Visit>
void visit_fields(Options& t, Visit&& visit) {
  visit("batch_images", t.batch_images);
  visit("rays_per_image", t.rays_per_image);
  visit("lr", t.lr);
  visit("steps", t.steps);
  visit("val_every", t.val_every);
  visit("val_rays_per_image", t.val_rays_per_image);
  visit("val_images", t.val_images);
  visit("val_batch_images", t.val_batch_images);
  visit("checkpoint_every", t.checkpoint_every);
  visit("log_every", t.log_every);
  visit("threshold", t.threshold);
  visit("seed", t.seed);
  visit("workers", t.workers);
  visit("jitter_brightness", t.color_jitter.brightness);
  visit("jitter_contrast", t.color_jitter.contrast);
  visit("jitter_saturation", t.color_jitter.saturation);
  visit("jitter_hue", t.color_jitter.hue);
}

nlohmann::json options_to_json(const TrainOptions& t) {
  nlohmann::json j = nlohmann::json::object();
  visit_fields(t, [&](const char* key, const auto& value) { j[key] = value; });
  return j;
}

TrainOptions options_from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw Error("the \"train\" section must be a JSON object");
  TrainOptions t;
  const nlohmann::json known = options_to_json(t);
  for (const auto& [key, value] : j.items())
    if (!known.contains(key)) throw Error("unknown train config key '" + key + "'");
  visit_fields(t, [&](const char* key, auto& value) { read_json_field(j, key, value); });
  return t;
}

TrainConfig from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw Error("a training config must be a JSON object with \"model\" and \"train\" sections");
  for (const auto& [key, value] : j.items())
    if (key != "model" && key != "train") throw Error("unknown config section '" + key + "' (use \"model\", \"train\")");
  TrainConfig c;
  try {
    if (j.contains("model")) c.model = j["model"].get<ModelConfig>();
    if (j.contains("train")) c.train = options_from_json(j["train"]);
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("config: ") + e.what());
  }
  c.validate();
  return c;
}

nlohmann::json to_json(const TrainConfig& c) { return {{"model", c.model}, {"train", options_to_json(c.train)}}; }

}  // namespace

void TrainConfig::validate() const {
  model.validate();
  const TrainOptions& t = train;
  const auto positive = [](const char* name, double v) {
    if (!(v > 0)) throw Error(std::string("train.") + name + " must be positive, got " + std::to_string(v));
  };
  positive("batch_images", t.batch_images);
  positive("rays_per_image", t.rays_per_image);
  positive("lr", t.lr);
  positive("steps", static_cast<double>(t.steps));
  positive("val_every", t.val_every);
  positive("val_rays_per_image", t.val_rays_per_image);
  positive("val_batch_images", t.val_batch_images);
  positive("checkpoint_every", t.checkpoint_every);
  positive("log_every", t.log_every);
  positive("workers", t.workers);
  if (t.val_images < 0) throw Error("train.val_images must be 0 (all) or positive");
  if (!(t.threshold > 0 && t.threshold < 1)) throw Error("train.threshold must lie in (0, 1)");
  t.color_jitter.validate();
}

std::string to_json_text(const TrainConfig& config) { return to_json(config).dump(2) + "\n"; }

TrainConfig train_config_from_json_text(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw Error("config '" + source + "' is not valid JSON: " + e.what());
  }
  try {
    return from_json(j);
  } catch (const Error& e) {
    throw Error("config '" + source + "': " + e.what());
  }
}

TrainConfig load_train_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("cannot read config '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  return train_config_from_json_text(text.str(), path);
}

void apply_overrides(TrainConfig& config, const std::vector<std::string>& assignments) {
  nlohmann::json j = to_json(config);
  for (const std::string& assignment : assignments) {
    const std::size_t eq = assignment.find('='), dot = assignment.find('.');
    if (eq == std::string::npos || dot == std::string::npos || dot > eq)
      throw Error("override '" + assignment + "' must look like section.key=value (e.g. train.lr=3e-4)");
    const std::string section = assignment.substr(0, dot), key = assignment.substr(dot + 1, eq - dot - 1);
    nlohmann::json value;
    try {
      value = nlohmann::json::parse(assignment.substr(eq + 1));
    } catch (const std::exception&) {
      value = assignment.substr(eq + 1);  // a bare string
    }
    if (!j.contains(section)) throw Error("override '" + assignment + "': unknown section '" + section + "'");
    if (!j[section].contains(key)) throw Error("override '" + assignment + "': unknown key '" + section + "." + key + "'");
    j[section][key] = value;
  }
  try {
    config = from_json(j);  // validated once, after all of them: one may depend on another
  } catch (const Error& e) {
    std::string all;
    for (const std::string& a : assignments) all += (all.empty() ? "" : ", ") + a;
    throw Error("override" + std::string(assignments.size() > 1 ? "s " : " ") + all + ": " + e.what());
  }
}

void apply_override(TrainConfig& config, const std::string& assignment) { apply_overrides(config, {assignment}); }

TrainConfig resolve_train_config(const std::string& config_path, const std::string& run_dir, bool resume,
                                 const std::vector<std::string>& overrides) {
  if (resume && !config_path.empty())
    throw Error("a resumed run continues with its own config.json; give overrides instead of a config file");
  TrainConfig c = resume                ? load_train_config(run_dir + "/config.json")
                  : config_path.empty() ? TrainConfig{}
                                        : load_train_config(config_path);
  apply_overrides(c, overrides);
  c.validate();
  return c;
}

}  // namespace rayonet

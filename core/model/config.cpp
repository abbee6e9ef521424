#include "core/model/config.hpp"

#include <nlohmann/json.hpp>
#include <set>

#include "runtime/error.hpp"

namespace rayonet {

void ModelConfig::validate() const {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw Error("invalid model config: " + what);
  };
  require(image_size >= 32 && image_size % 32 == 0, "image_size must be a positive multiple of 32");
  for (int w : widths) require(w > 0, "widths must be positive");
  require(global_dim > 0 && local_dim > 0 && hidden_dim > 0, "global_dim, local_dim and hidden_dim must be positive");
  // The first mixer block is ResnetBlockFC(2 + local_dim -> hidden_dim) with hidden width
  // min(in, out); the decoder implements the reference's case, in >= out (258 -> 256).
  require(mixer_in() >= hidden_dim, "hidden_dim must not exceed local_dim + 2 (the mixer's input width)");
  require(mixer_blocks >= 1, "mixer_blocks must be at least 1");
  require(decoder_blocks >= 1, "decoder_blocks must be at least 1");
  require(samples >= 1, "samples must be at least 1");
  require(depth_min > 0 && depth_max > depth_min, "need 0 < depth_min < depth_max");
  require(default_scale > 0, "default_scale must be positive");
}

ModelConfig ModelConfig::tiny() {
  ModelConfig c;
  c.image_size = 64;
  c.widths = {8, 8, 16, 16};
  c.global_dim = 16;
  c.local_dim = 16;
  c.hidden_dim = 16;
  c.mixer_blocks = 2;
  c.decoder_blocks = 2;
  c.samples = 8;
  return c;
}

void to_json(nlohmann::json& j, const ModelConfig& c) {
  j = {{"image_size", c.image_size},     {"widths", c.widths},
       {"global_dim", c.global_dim},     {"local_dim", c.local_dim},
       {"hidden_dim", c.hidden_dim},     {"mixer_blocks", c.mixer_blocks},
       {"decoder_blocks", c.decoder_blocks}, {"samples", c.samples},
       {"depth_min", c.depth_min},       {"depth_max", c.depth_max},
       {"default_scale", c.default_scale}};
}

void from_json(const nlohmann::json& j, ModelConfig& c) {
  if (!j.is_object()) throw Error("model config must be a JSON object");
  static const std::set<std::string> known = {"image_size", "widths",         "global_dim", "local_dim",
                                              "hidden_dim", "mixer_blocks",   "decoder_blocks", "samples",
                                              "depth_min",  "depth_max",      "default_scale"};
  for (const auto& [key, value] : j.items())
    if (!known.count(key)) throw Error("unknown model config key '" + key + "'");
  try {
    c.image_size = j.value("image_size", c.image_size);
    c.widths = j.value("widths", c.widths);
    c.global_dim = j.value("global_dim", c.global_dim);
    c.local_dim = j.value("local_dim", c.local_dim);
    c.hidden_dim = j.value("hidden_dim", c.hidden_dim);
    c.mixer_blocks = j.value("mixer_blocks", c.mixer_blocks);
    c.decoder_blocks = j.value("decoder_blocks", c.decoder_blocks);
    c.samples = j.value("samples", c.samples);
    c.depth_min = j.value("depth_min", c.depth_min);
    c.depth_max = j.value("depth_max", c.depth_max);
    c.default_scale = j.value("default_scale", c.default_scale);
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("model config: ") + e.what());
  }
  c.validate();
}

}  // namespace rayonet

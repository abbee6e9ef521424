#include "core/model/config.hpp"

#include <nlohmann/json.hpp>

#include "core/io/json_field.hpp"
#include "runtime/error.hpp"

namespace rayonet {

void ModelConfig::validate() const {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw Error("invalid model config: " + what);
  };
  // The upper bounds are far above any network rayonet runs; they keep the sums and products of
  // the sizes below (mixer_in, local_concat_channels, weight counts) from overflowing.
  constexpr int kMaxWidth = 1 << 16;
  require(image_size >= 32 && image_size <= 8192 && image_size % 32 == 0,
          "image_size must be a multiple of 32 in [32, 8192]");
  for (int w : widths) require(w > 0 && w <= kMaxWidth, "widths must lie in [1, 65536]");
  require(global_dim > 0 && local_dim > 0 && hidden_dim > 0 && global_dim <= kMaxWidth && local_dim <= kMaxWidth &&
              hidden_dim <= kMaxWidth,
          "global_dim, local_dim and hidden_dim must lie in [1, 65536]");
  // The first mixer block is ResnetBlockFC(2 + local_dim -> hidden_dim) with hidden width
  // min(in, out); the decoder implements the reference's case, in >= out (258 -> 256).
  require(mixer_in() >= hidden_dim, "hidden_dim must not exceed local_dim + 2 (the mixer's input width)");
  require(mixer_blocks >= 1 && mixer_blocks <= 1024, "mixer_blocks must lie in [1, 1024]");
  require(decoder_blocks >= 1 && decoder_blocks <= 1024, "decoder_blocks must lie in [1, 1024]");
  require(samples >= 1 && samples <= kMaxWidth, "samples must lie in [1, 65536]");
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

namespace {

// Every key of the config with its member, in the one list that to_json, from_json and the
// check for unknown keys read.
template <class Config, class Visit>
void visit_fields(Config& c, Visit&& visit) {
  visit("image_size", c.image_size);
  visit("widths", c.widths);
  visit("global_dim", c.global_dim);
  visit("local_dim", c.local_dim);
  visit("hidden_dim", c.hidden_dim);
  visit("mixer_blocks", c.mixer_blocks);
  visit("decoder_blocks", c.decoder_blocks);
  visit("samples", c.samples);
  visit("depth_min", c.depth_min);
  visit("depth_max", c.depth_max);
  visit("default_scale", c.default_scale);
}

}  // namespace

void to_json(nlohmann::json& j, const ModelConfig& c) {
  j = nlohmann::json::object();
  visit_fields(c, [&](const char* key, const auto& value) { j[key] = value; });
}

void from_json(const nlohmann::json& j, ModelConfig& c) {
  if (!j.is_object()) throw Error("model config must be a JSON object");
  static const nlohmann::json known = ModelConfig{};
  for (const auto& [key, value] : j.items())
    if (!known.contains(key)) throw Error("unknown model config key '" + key + "'");
  try {
    visit_fields(c, [&](const char* key, auto& value) { read_json_field(j, key, value); });
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("model config: ") + e.what());
  }
  c.validate();
}

}  // namespace rayonet

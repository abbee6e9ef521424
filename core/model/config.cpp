#include "core/model/config.hpp"

#include <nlohmann/json.hpp>
#include <set>

#include "core/io/json_integer.hpp"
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
    c.image_size = json_integer(j, "image_size", c.image_size);
    if (j.contains("widths")) {
      const nlohmann::json& widths = j["widths"];
      if (!widths.is_array() || widths.size() != c.widths.size()) throw Error("'widths' must be an array of 4 integers");
      for (std::size_t k = 0; k < c.widths.size(); ++k) c.widths[k] = json_integer<int>(widths[k], "'widths'");
    }
    c.global_dim = json_integer(j, "global_dim", c.global_dim);
    c.local_dim = json_integer(j, "local_dim", c.local_dim);
    c.hidden_dim = json_integer(j, "hidden_dim", c.hidden_dim);
    c.mixer_blocks = json_integer(j, "mixer_blocks", c.mixer_blocks);
    c.decoder_blocks = json_integer(j, "decoder_blocks", c.decoder_blocks);
    c.samples = json_integer(j, "samples", c.samples);
    c.depth_min = j.value("depth_min", c.depth_min);
    c.depth_max = j.value("depth_max", c.depth_max);
    c.default_scale = j.value("default_scale", c.default_scale);
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("model config: ") + e.what());
  }
  c.validate();
}

}  // namespace rayonet

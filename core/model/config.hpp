// The Ray-ONet architecture and ray-sampling configuration. The defaults are the values of
// ../shared/docs/SPEC.md; small configurations exist for tests, the default is what ships.
#pragma once

#include <array>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace rayonet {

struct ModelConfig {
  int image_size = 224;                          // encoder input, square
  std::array<int, 4> widths = {64, 128, 256, 512};  // ResNet-18 stage widths (conv1 has widths[0])
  int global_dim = 256;   // D_global: z
  int local_dim = 256;    // D_local: channels of the local map C
  int hidden_dim = 256;   // width of the mixer and decoder
  int mixer_blocks = 3;   // fc_geo1..3
  int decoder_blocks = 5; // block0..4
  int samples = 128;      // M: depth samples (logits) per ray
  float depth_min = 0.63f;
  float depth_max = 2.16f;
  float default_scale = 1.5f;  // s when the camera is unknown

  // Mixer input width: p (2) then C_p.
  int mixer_in() const { return 2 + local_dim; }
  // Decoder condition width: z then s.
  int condition_dim() const { return global_dim + 1; }
  // Channels of the concatenated multi-scale map before conv_local.
  int local_concat_channels() const { return widths[0] + widths[0] + widths[1] + widths[2]; }

  // Throws Error when a value is out of range or inconsistent.
  void validate() const;

  static ModelConfig tiny();  // a few-thousand-parameter network for tests
};

void to_json(nlohmann::json& j, const ModelConfig& c);
// Missing keys keep their defaults; unknown keys are an error (a typo must not pass silently).
void from_json(const nlohmann::json& j, ModelConfig& c);

}  // namespace rayonet

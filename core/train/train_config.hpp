// What a training run does: the model architecture and the optimisation and data options.
// Stored as JSON {"model": {...}, "train": {...}}: the defaults are SPEC.md's (Adam, lr 1e-4,
// batch 64 x 1024 rays, validation with 2048 rays per image, IoU at 0.2). A run folder keeps
// the config it actually used in config.json.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/data/color_jitter.hpp"
#include "core/model/config.hpp"

namespace rayonet {

struct TrainOptions {
  int batch_images = 64;
  int rays_per_image = 1024;
  double lr = 1e-4;
  std::int64_t steps = 100000;       // total optimiser steps of the run
  int val_every = 1000;              // validate every this many steps (and at the end)
  int val_rays_per_image = 2048;
  int val_images = 0;                // validate on the first this many val objects; 0: all
  int val_batch_images = 16;
  int checkpoint_every = 500;        // write last.safetensors every this many steps (and at each validation)
  int log_every = 10;                // a JSONL record every this many steps
  float threshold = 0.2f;            // IoU threshold on probabilities
  std::uint64_t seed = 0;            // weight initialisation and the data stream
  int workers = 2;                   // data loader threads
  // Training images' augmentation; off by default (SPEC has none). JSON keys jitter_brightness,
  // jitter_contrast, jitter_saturation, jitter_hue.
  data::ColorJitter color_jitter;
};

struct TrainConfig {
  ModelConfig model;
  TrainOptions train;

  void validate() const;  // Error on an out-of-range value
};

std::string to_json_text(const TrainConfig& config);  // pretty-printed, with a final newline
// Parses {"model": {...}, "train": {...}}; missing keys keep their defaults, unknown keys are an
// Error (so a typo never passes silently). `source` names the text in errors.
TrainConfig train_config_from_json_text(const std::string& text, const std::string& source);
TrainConfig load_train_config(const std::string& path);

// Applies "section.key=value" (e.g. "train.lr=3e-4", "model.image_size=128"); the value is
// parsed as JSON (numbers, arrays such as [8,8,16,16]). Error for an unknown key or bad value.
void apply_override(TrainConfig& config, const std::string& assignment);
// Several at once, validated together at the end (so model.local_dim and model.hidden_dim can
// change together).
void apply_overrides(TrainConfig& config, const std::vector<std::string>& assignments);

// The config a run uses: run_dir/config.json when resuming (config_path must then be empty),
// else config_path (empty: the defaults); then the overrides in order; validated.
TrainConfig resolve_train_config(const std::string& config_path, const std::string& run_dir, bool resume,
                                 const std::vector<std::string>& overrides);

}  // namespace rayonet

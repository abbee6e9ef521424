// What follows an applied step of a TrainingRun (core/train/trainer.hpp): the throughput
// statistics of the progress report, a log line every train.log_every steps, a validation
// every train.val_every steps (best.safetensors on a new best IoU, its log line, the curves
// redrawn), last.safetensors every train.checkpoint_every steps and at each validation, and
// all of them at the last step. Rank 0 alone writes files.
#pragma once

#include <cstdint>

#include "core/data/scheduler.hpp"
#include "core/train/trainer.hpp"
#include "core/train/training_state.hpp"

namespace rayonet {

class AfterStep {
 public:
  AfterStep(TrainingState& s, TrainSummary& summary) : s_(s), summary_(summary) {}

  // What one step gave.
  struct Step {
    double loss = 0, grad_norm = 0;  // averaged over the ranks
    double seconds = 0, data_wait = 0;
    std::int64_t images = 0, rays = 0, epoch = 0;  // of this rank's batch
  };
  StepReport run(const Step& step);

  bool saved() const { return saved_; }  // last.safetensors holds the current step

 private:
  // The throughput over the steps since the last log line, the ETA, and the log line.
  StepReport statistics(const Step& step);
  void validate(StepReport& r);

  TrainingState& s_;
  TrainSummary& summary_;
  double window_loss_ = 0, window_time_ = 0, window_wait_ = 0, smoothed_step_ = 0;
  std::int64_t window_steps_ = 0;
  bool saved_ = false;
};

}  // namespace rayonet

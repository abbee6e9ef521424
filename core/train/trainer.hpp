// Training Ray-ONet (SPEC.md section 2) on one OpenCL device: ray batches streamed by the
// BatchScheduler, BCE on logits, Adam; validation on the val split (ray IoU at the threshold
// and loss); atomic checkpoints in the run folder; exact resume.
//
// Run folder: config.json (the config used), last.safetensors (weights, BN statistics, Adam
// state, step; written every checkpoint_every steps, at each validation and at the end),
// best.safetensors (the weights with the best validation IoU so far), log.jsonl (metrics),
// curves.png (redrawn at each validation).
//
// Exact resume: everything a step depends on is in last.safetensors (weights, BN running
// statistics and counters, Adam moments and step) or is a pure function of the seed and the
// step (the data stream, see core/data/scheduler.hpp), and every kernel is deterministic, so N
// steps straight and N/2 + resume + N/2 give bitwise-identical weights.
//
// A step is the parts of core/train/step_phases.hpp (forward and backward on the local batch,
// the gradient averaged over the ranks, the finiteness check, Adam), then those of
// core/train/after_step.hpp (statistics, log, validation, checkpoints).
//
// Data parallel (TrainStart::comm, `mpirun -np N rayonet train`): N ranks share every batch;
// with synchronised batch norm they train what one process would on the whole batch, up to
// summation-order rounding (tests/mpi/test_distributed.cpp).
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/data/dataset.hpp"
#include "core/train/train_config.hpp"
#include "runtime/context.hpp"

namespace rayonet {

// A non-finite loss or gradient: the step is not applied and nothing is written.
class NonFiniteError : public Error {
 public:
  using Error::Error;
};

class Communicator;
struct TrainingState;

struct TrainStart {
  bool resume = false;         // continue from run/last.safetensors
  std::string init_encoder;    // a converted torchvision ResNet-18 (new runs only)
  // Data-parallel training (core/train/distributed.hpp); null: one process. Rank r of N
  // trains on images [r * B / N, (r + 1) * B / N) of every global batch of B images (B must
  // divide by N), gradients are averaged over the ranks before each Adam step, so parameters
  // stay identical on all ranks. Rank 0 alone reads the checkpoint it resumes from (and
  // broadcasts it) and writes checkpoints, the log and the curves; validation is shared out.
  std::shared_ptr<Communicator> comm;
  // With N > 1: BatchNorm batch statistics over the global batch (synchronised: the same
  // result as one process on the whole batch, up to rounding) or over each rank's share
  // (per rank: no communication inside the layers; rank 0's running statistics are saved).
  bool sync_batchnorm = true;
};

struct StepReport {
  std::int64_t step = 0, steps = 0;
  double loss = 0, grad_norm = 0;
  double images_per_s = 0, rays_per_s = 0;  // over the steps since the last report
  double data_wait_share = 0;               // share of step time spent waiting for batches
  double eta_s = 0;
  bool validated = false;
  double val_loss = 0, val_iou = 0, best_iou = 0;
};

// Phase times of the steps run so far, in seconds (the breakdown of a step).
struct StepTimes {
  double data_wait = 0, upload = 0, forward = 0, loss = 0, backward = 0, check = 0, optimizer = 0;
  // data parallel: averaging the gradient over the ranks (read back, allreduce, write), and
  // the share of forward and backward spent in the batch-norm statistics allreduces
  double allreduce = 0, batchnorm_sync = 0;
  // forward and backward split into the encoder (with C at the rays) and the mixer + decoder
  double encoder_forward = 0, decoder_forward = 0, decoder_backward = 0, encoder_backward = 0;
  std::int64_t steps = 0;
};

struct TrainSummary {
  std::int64_t first_step = 0, last_step = 0;
  bool stopped = false;  // interrupted by the stop flag
  double best_iou = -1;
  std::int64_t best_step = 0;
  double last_val_iou = -1;
  StepTimes times;
};

class TrainingRun {
 public:
  // Checks the data (train and val splits load, sample counts match the model) and prepares
  // the run folder: a new run writes config.json and refuses a folder that holds a
  // checkpoint already; a resumed run loads last.safetensors and cuts the log back to it.
  TrainingRun(Context& ctx, TrainConfig config, std::string data_dir, std::string run_dir, TrainStart start = {});
  ~TrainingRun();

  // Trains until config.train.steps, or until *stop becomes true (then last.safetensors is
  // written for the step reached). report is called after every step.
  TrainSummary run(const std::function<void(const StepReport&)>& report = {}, const std::atomic<bool>* stop = nullptr);

  // Validation of the current weights: mean per-image ray IoU and mean loss.
  struct Validation {
    double loss = 0, iou = 0;
  };
  Validation validate();

  std::int64_t step() const;
  const TrainConfig& config() const;
  // Objects listed in the train or val split but without their `done` marker (an unfinished
  // prepare): left out of the run, for the caller to report.
  const std::vector<data::DatasetObject>& incomplete_objects() const;

 private:
  std::unique_ptr<TrainingState> state_;
};

}  // namespace rayonet

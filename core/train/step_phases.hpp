// The phases of one optimisation step of a TrainingRun (core/train/trainer.hpp), in order:
//   LocalStep       upload, forward and backward on this rank's batch
//   GradientReduce  data parallel: the gradient and the loss averaged over the ranks
//   GradientCheck   the loss and every gradient value finite, else NonFiniteError
//   apply_adam      the Adam step on the parameters
// Each adds its seconds to StepTimes. During a run the network times its parts
// (RayONet::set_timing), which drains the queue at the end of forward and of backward, and
// uploads and read-backs are blocking, so a phase needs ctx.finish() only where it ends with
// kernels still queued.
#pragma once

#include <atomic>
#include <chrono>

#include "core/data/scheduler.hpp"
#include "core/ops/adam.hpp"
#include "core/train/trainer.hpp"
#include "core/train/training_state.hpp"

namespace rayonet {

// Seconds between consecutive laps: the phases of a step run back to back.
class PhaseClock {
 public:
  double lap();
  double since_start() const;

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_ = Clock::now(), last_ = start_;
};

class LocalStep {
 public:
  explicit LocalStep(Context& ctx) : ctx_(ctx), loss_(Tensor::empty(ctx, {1})) {}
  // Leaves the gradient of the mean BCE over this rank's rays in net.weights().flat_grads();
  // returns that loss.
  double run(RayONet& net, const data::HostBatch& batch, StepTimes& times, PhaseClock& clock);

 private:
  Context& ctx_;
  Tensor loss_;
};

class GradientReduce {
 public:
  GradientReduce(Context& ctx, Communicator& comm, const Tensor& grads) : ctx_(ctx), comm_(comm), grads_(grads) {}
  struct Result {
    double loss = 0;    // the mean over the ranks
    bool stop = false;  // some rank was asked to stop (so all stop after this step)
  };
  // One rank: the loss as it is. N ranks: each rank's loss averages over its own rays (a 1/N
  // share of the global batch's), so the global-batch gradient is the mean of the ranks'
  // gradients (with synchronised BN too: its backward sums the statistics path over all
  // ranks).
  Result run(double loss, bool stop_requested, StepTimes& times, PhaseClock& clock);

 private:
  Context& ctx_;
  Communicator& comm_;
  Tensor grads_;
};

class GradientCheck {
 public:
  GradientCheck(Context& ctx, const Tensor& grads);
  // Returns the gradient's norm; throws NonFiniteError (and logs the event on rank 0) when
  // the loss or any gradient value is not finite.
  double run(TrainingState& s, double loss, StepTimes& times, PhaseClock& clock);

 private:
  Context& ctx_;
  Tensor rows_, zero_, sum_, squares_;
};

// Adam on the parameters with the gradient, then the step counters.
void apply_adam(TrainingState& s, const AdamConfig& adam, StepTimes& times, PhaseClock& clock);

}  // namespace rayonet

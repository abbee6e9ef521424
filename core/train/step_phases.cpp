#include "core/train/step_phases.hpp"

#include <cmath>
#include <filesystem>

#include "core/ops/loss.hpp"
#include "core/ops/pointwise.hpp"
#include "core/ops/reduce.hpp"

namespace rayonet {

namespace {

// Gradient averaging: buckets of 4 Mi floats (16 MB), each summed while the next is read back.
constexpr std::size_t kBucket = std::size_t(1) << 22;

}  // namespace

double PhaseClock::lap() {
  const Clock::time_point now = Clock::now();
  const double s = std::chrono::duration<double>(now - last_).count();
  last_ = now;
  return s;
}

double PhaseClock::since_start() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

double LocalStep::run(RayONet& net, const data::HostBatch& hb, StepTimes& times, PhaseClock& clock) {
  const std::int64_t B = hb.images, T = hb.rays, M = hb.samples;
  const RayBatch batch = RayBatch::from_host(ctx_, hb.image_size, hb.image, hb.points, hb.scales);
  const Tensor targets = Tensor::from_host(ctx_, {B * T, M}, hb.occupancy);
  times.upload += clock.lap();
  const Tensor logits = net.forward(batch, BatchNormMode::Train);
  times.forward += clock.lap();
  bce_with_logits_forward(ctx_, logits, targets, loss_);
  Tensor dlogits = Tensor::empty(ctx_, logits.shape());
  bce_with_logits_backward(ctx_, logits, targets, 1.0f, dlogits);
  const double loss = loss_.to_host(ctx_)[0];  // a blocking read: the loss kernels end here
  times.loss += clock.lap();
  net.backward(dlogits);
  times.backward += clock.lap();
  return loss;
}

GradientReduce::Result GradientReduce::run(double loss, bool stop_requested, StepTimes& times, PhaseClock& clock) {
  const int ranks = comm_.size();
  if (ranks == 1) return {loss, false};
  comm_.allreduce_sum_buckets(
      static_cast<std::size_t>(grads_.numel()), kBucket,
      [&](std::size_t off, std::size_t count, float* dst) { ctx_.read(grads_.buffer().slice(off, count), dst); },
      [&](std::size_t off, std::size_t count, const float* src) { ctx_.write(grads_.buffer().slice(off, count), src); },
      "allreduce of the gradients");
  scale_forward(ctx_, grads_, 1.0f / static_cast<float>(ranks), grads_);
  double small[2] = {loss, stop_requested ? 1.0 : 0.0};
  comm_.allreduce_sum(small, 2, "allreduce of the loss");
  ctx_.finish();  // the scaling kernel counts in this phase's time
  times.allreduce += clock.lap();
  return {small[0] / ranks, small[1] > 0};
}

// The gradient seen as [n / width, width] rows, so the check's reduction runs in parallel over
// `width` columns (a power of two dividing n); the host adds the column sums.
GradientCheck::GradientCheck(Context& ctx, const Tensor& grads) : ctx_(ctx) {
  const std::int64_t n = grads.numel();
  std::int64_t width = 256;
  while (n % width != 0) width /= 2;
  rows_ = grads.view({n / width, width});
  zero_ = Tensor::zeros(ctx, {width});
  sum_ = Tensor::empty(ctx, {width});
  squares_ = Tensor::empty(ctx, {width});
}

double GradientCheck::run(TrainingState& s, double loss, StepTimes& times, PhaseClock& clock) {
  // A non-finite value anywhere in the gradient makes its sum or sum of squares non-finite.
  channel_sums(ctx_, rows_, rows_, zero_, rows_layout(rows_), sum_, squares_);
  double total = 0, squares = 0;
  for (float v : sum_.to_host(ctx_)) total += v;
  for (float v : squares_.to_host(ctx_)) squares += v;
  const double norm = std::sqrt(squares);
  times.check += clock.lap();
  if (std::isfinite(loss) && std::isfinite(norm) && std::isfinite(total)) return norm;
  if (s.lead) s.log.append({{"step", s.step + 1}, {"event", "non-finite"}, {"loss", std::isfinite(loss) ? loss : -1}});
  const std::string last = s.path("last.safetensors");
  throw NonFiniteError("step " + std::to_string(s.step + 1) + ": " +
                       (std::isfinite(loss) ? "the gradient is not finite (norm " + std::to_string(norm) + ")"
                                            : "the loss is " + std::to_string(loss)) +
                       ". The step was not applied; " +
                       (std::filesystem::exists(last) ? "'" + last + "' is untouched"
                                                      : std::string("no checkpoint had been written yet")) +
                       ". A lower train.lr usually helps.");
}

void apply_adam(TrainingState& s, const AdamConfig& adam, StepTimes& times, PhaseClock& clock) {
  ModelWeights& w = s.net.weights();
  Tensor params = w.flat_params();
  adam_step(s.ctx, params, w.flat_grads(), s.optimizer.m, s.optimizer.v, ++s.optimizer.step, adam);
  s.ctx.finish();  // Adam's kernels count in this phase's time, not in the next step's upload
  times.optimizer += clock.lap();
  ++times.steps;
  ++s.step;
}

}  // namespace rayonet

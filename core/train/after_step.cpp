#include "core/train/after_step.hpp"

#include "core/train/plot.hpp"
#include "core/train/validation.hpp"

namespace rayonet {

StepReport AfterStep::run(const Step& step) {
  const TrainOptions& t = s_.config.train;
  StepReport r = statistics(step);
  if (s_.step % t.val_every == 0 || s_.step == t.steps) validate(r);
  r.best_iou = s_.best_iou;
  saved_ = r.validated || s_.step % t.checkpoint_every == 0 || s_.step == t.steps;
  if (saved_ && s_.lead) s_.save_last();
  return r;
}

StepReport AfterStep::statistics(const Step& step) {
  const TrainOptions& t = s_.config.train;
  smoothed_step_ = smoothed_step_ == 0 ? step.seconds : 0.9 * smoothed_step_ + 0.1 * step.seconds;
  window_loss_ += step.loss;
  window_time_ += step.seconds;
  window_wait_ += step.data_wait;
  ++window_steps_;
  StepReport r;
  r.step = s_.step;
  r.steps = t.steps;
  r.loss = step.loss;
  r.grad_norm = step.grad_norm;
  r.images_per_s = static_cast<double>(window_steps_ * step.images * s_.comm->size()) / window_time_;
  r.rays_per_s = r.images_per_s * static_cast<double>(step.rays);
  r.data_wait_share = window_wait_ / window_time_;
  r.eta_s = smoothed_step_ * static_cast<double>(t.steps - s_.step);
  if (s_.lead && (s_.step % t.log_every == 0 || s_.step == t.steps)) {
    s_.log.append({{"step", s_.step},
                   {"loss", window_loss_ / static_cast<double>(window_steps_)},
                   {"grad_norm", step.grad_norm},
                   {"images_per_s", r.images_per_s},
                   {"rays_per_s", r.rays_per_s},
                   {"data_wait_share", r.data_wait_share},
                   {"epoch", step.epoch}});
    window_loss_ = window_time_ = window_wait_ = 0;
    window_steps_ = 0;
  }
  return r;
}

void AfterStep::validate(StepReport& r) {
  const TrainingRun::Validation v = validate_run(s_);
  r.validated = true;
  r.val_loss = v.loss;
  r.val_iou = v.iou;
  summary_.last_val_iou = v.iou;
  const bool best = v.iou > s_.best_iou;
  if (best) {
    s_.best_iou = v.iou;
    s_.best_step = s_.step;
    if (s_.lead) s_.save_best();
  }
  if (s_.lead) {
    s_.log.append({{"step", s_.step}, {"val_loss", v.loss}, {"val_iou", v.iou}, {"best", best}});
    plot_training_curves(s_.log.read(), s_.path("curves.png"));
  }
}

}  // namespace rayonet

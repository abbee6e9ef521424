#include "core/train/trainer.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/data/scheduler.hpp"
#include "core/io/atomic_file.hpp"
#include "core/model/checkpoint.hpp"
#include "core/model/rayonet.hpp"
#include "core/ops/adam.hpp"
#include "core/ops/loss.hpp"
#include "core/ops/reduce.hpp"
#include "core/train/metrics_log.hpp"
#include "core/train/plot.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point& t) {
  const Clock::time_point now = Clock::now();
  const double s = std::chrono::duration<double>(now - t).count();
  t = now;
  return s;
}

std::string format_double(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

double metadata_double(const std::map<std::string, std::string>& m, const std::string& key, double fallback) {
  const auto it = m.find(key);
  return it == m.end() ? fallback : std::stod(it->second);
}

}  // namespace

struct TrainingRun::State {
  Context& ctx;
  TrainConfig config;
  std::string data_dir, run_dir;
  RayONet net;
  OptimizerState optimizer;
  std::vector<data::DatasetObject> train_objects, val_objects;
  MetricsLog log;
  std::int64_t step = 0;
  double best_iou = -1;
  std::int64_t best_step = 0;

  State(Context& c, TrainConfig cfg, std::string data, std::string run)
      : ctx(c),
        config(std::move(cfg)),
        data_dir(std::move(data)),
        run_dir(std::move(run)),
        net(c, config.model),
        optimizer(OptimizerState::zeros(c, net.weights())),
        log((fs::path(run_dir) / "log.jsonl").string()) {}

  std::string path(const char* name) const { return (fs::path(run_dir) / name).string(); }

  void save_last() {
    CheckpointSaveOptions o;
    o.optimizer = &optimizer;
    o.training_step = step;
    o.metadata = {{"best_val_iou", format_double(best_iou)},
                  {"best_step", std::to_string(best_step)},
                  {"train_config", to_json_text(config)}};
    save_checkpoint(ctx, path("last.safetensors"), net.weights(), o);
  }

  void save_best() {
    CheckpointSaveOptions o;
    o.training_step = step;
    o.metadata = {{"val_iou", format_double(best_iou)}, {"train_config", to_json_text(config)}};
    save_checkpoint(ctx, path("best.safetensors"), net.weights(), o);
  }
};

TrainingRun::TrainingRun(Context& ctx, TrainConfig config, std::string data_dir, std::string run_dir, TrainStart start) {
  config.validate();
  fs::create_directories(run_dir);
  const std::string last = (fs::path(run_dir) / "last.safetensors").string();
  if (start.resume) {
    if (!fs::exists(last)) throw Error("cannot resume: '" + last + "' does not exist");
    if (!start.init_encoder.empty()) throw Error("--init-encoder applies to new runs only, not to --resume");
    const ModelConfig saved = checkpoint_config(last);
    if (nlohmann::json(saved) != nlohmann::json(config.model))
      throw Error("cannot resume: the model config differs from the one '" + last + "' was trained with");
  } else if (fs::exists(last)) {
    throw Error("'" + run_dir + "' already holds a run (last.safetensors): pass --resume or choose another folder");
  }
  state_ = std::make_unique<State>(ctx, std::move(config), std::move(data_dir), run_dir);
  State& s = *state_;
  const TrainConfig& c = s.config;

  s.train_objects = data::list_split(s.data_dir, "train");
  s.val_objects = data::list_split(s.data_dir, "val");
  if (c.train.val_images > 0 && static_cast<std::size_t>(c.train.val_images) < s.val_objects.size())
    s.val_objects.resize(static_cast<std::size_t>(c.train.val_images));
  const data::ObjectRays first = data::load_object_rays(s.train_objects.front());
  if (first.samples != c.model.samples)
    throw Error("the dataset has " + std::to_string(first.samples) + " samples per ray, the model " +
                std::to_string(c.model.samples) + " (model.samples)");

  if (start.resume) {
    const CheckpointContents contents = load_checkpoint(ctx, last, s.net.weights(), &s.optimizer);
    s.step = contents.training_step;
    s.best_iou = metadata_double(contents.metadata, "best_val_iou", -1);
    s.best_step = static_cast<std::int64_t>(metadata_double(contents.metadata, "best_step", 0));
    s.log.truncate_after(s.step);
  } else {
    s.net.weights().initialize(ctx, c.train.seed);
    if (!start.init_encoder.empty()) load_encoder_init(ctx, start.init_encoder, s.net.weights());
    fs::remove(s.log.path());
  }
  write_file_atomically(s.path("config.json"), [&](std::ostream& out) { out << to_json_text(c); });
}

TrainingRun::~TrainingRun() = default;

std::int64_t TrainingRun::step() const { return state_->step; }
const TrainConfig& TrainingRun::config() const { return state_->config; }

TrainingRun::Validation TrainingRun::validate() {
  State& s = *state_;
  const TrainConfig& c = s.config;
  data::SchedulerOptions o;
  o.batch_images = c.train.val_batch_images;
  o.rays_per_image = c.train.val_rays_per_image;
  o.image_size = c.model.image_size;
  o.seed = c.train.seed;
  o.train = false;
  o.workers = c.train.workers;
  data::BatchScheduler scheduler(s.val_objects, o);
  double loss_sum = 0, iou_sum = 0;
  std::int64_t images = 0;
  Tensor loss = Tensor::empty(s.ctx, {1});
  while (std::optional<data::HostBatch> hb = scheduler.next()) {
    const std::int64_t B = hb->images, T = hb->rays, M = hb->samples;
    const RayBatch batch = RayBatch::from_host(s.ctx, hb->image_size, hb->image, hb->points, hb->scales);
    const Tensor targets = Tensor::from_host(s.ctx, {B * T, M}, hb->occupancy);
    const Tensor logits = s.net.forward(batch, BatchNormMode::Eval);
    bce_with_logits_forward(s.ctx, logits, targets, loss);
    loss_sum += static_cast<double>(loss.to_host(s.ctx)[0]) * static_cast<double>(B);
    for (std::int64_t i = 0; i < B; ++i)
      iou_sum += ray_iou(s.ctx, logits.slice_rows(i * T, T), targets.slice_rows(i * T, T), c.train.threshold).iou();
    images += B;
  }
  return {loss_sum / static_cast<double>(images), iou_sum / static_cast<double>(images)};
}

TrainSummary TrainingRun::run(const std::function<void(const StepReport&)>& report, const std::atomic<bool>* stop) {
  State& s = *state_;
  const TrainConfig& c = s.config;
  Context& ctx = s.ctx;
  TrainSummary summary;
  summary.first_step = s.step;
  if (s.step >= c.train.steps) {
    summary.last_step = s.step;
    summary.best_iou = s.best_iou;
    summary.best_step = s.best_step;
    return summary;
  }

  data::SchedulerOptions o;
  o.batch_images = c.train.batch_images;
  o.rays_per_image = c.train.rays_per_image;
  o.image_size = c.model.image_size;
  o.seed = c.train.seed;
  o.train = true;
  o.workers = c.train.workers;
  o.first_batch = s.step;  // step k (from 1) trains on stream batch k - 1
  data::BatchScheduler scheduler(s.train_objects, o);

  ModelWeights& w = s.net.weights();
  Tensor params = w.flat_params(), grads = w.flat_grads();
  const std::int64_t n_params = params.numel();
  // The gradient seen as [n / width, width] rows, so the check's reduction runs in parallel
  // over `width` columns (a power of two dividing n); the host adds the column sums.
  std::int64_t width = 256;
  while (n_params % width != 0) width /= 2;
  const Tensor grads_rows = grads.view({n_params / width, width}), zero = Tensor::zeros(ctx, {width});
  Tensor grad_sum = Tensor::empty(ctx, {width}), grad_sq = Tensor::empty(ctx, {width});
  Tensor loss = Tensor::empty(ctx, {1});
  AdamConfig adam;
  adam.lr = c.train.lr;

  s.net.set_timing(true);  // the queue is drained between phases anyway (ctx.finish below)
  double window_loss = 0, window_time = 0, window_wait = 0, smoothed_step = 0;
  std::int64_t window_steps = 0;
  bool saved = false;
  while (s.step < c.train.steps && !(stop && stop->load())) {
    Clock::time_point t = Clock::now();
    const Clock::time_point step_start = t;
    const data::HostBatch hb = *scheduler.next();
    const double wait = seconds_since(t);
    summary.times.data_wait += wait;
    const std::int64_t B = hb.images, T = hb.rays, M = hb.samples;
    const RayBatch batch = RayBatch::from_host(ctx, hb.image_size, hb.image, hb.points, hb.scales);
    const Tensor targets = Tensor::from_host(ctx, {B * T, M}, hb.occupancy);
    ctx.finish();
    summary.times.upload += seconds_since(t);

    Tensor logits = s.net.forward(batch, BatchNormMode::Train);
    ctx.finish();
    summary.times.forward += seconds_since(t);
    bce_with_logits_forward(ctx, logits, targets, loss);
    Tensor dlogits = Tensor::empty(ctx, logits.shape());
    bce_with_logits_backward(ctx, logits, targets, 1.0f, dlogits);
    ctx.finish();
    summary.times.loss += seconds_since(t);
    s.net.backward(dlogits);
    ctx.finish();
    summary.times.backward += seconds_since(t);

    // A non-finite value anywhere in the gradient makes its sum or sum of squares non-finite.
    channel_sums(ctx, grads_rows, grads_rows, zero, rows_layout(grads_rows), grad_sum, grad_sq);
    const double loss_value = loss.to_host(ctx)[0];
    double grad_total = 0, grad_squares = 0;
    for (float v : grad_sum.to_host(ctx)) grad_total += v;
    for (float v : grad_sq.to_host(ctx)) grad_squares += v;
    const double grad_norm = std::sqrt(grad_squares);
    summary.times.check += seconds_since(t);
    if (!std::isfinite(loss_value) || !std::isfinite(grad_norm) || !std::isfinite(grad_total)) {
      s.log.append({{"step", s.step + 1}, {"event", "non-finite"}, {"loss", std::isfinite(loss_value) ? loss_value : -1}});
      throw NonFiniteError("step " + std::to_string(s.step + 1) + ": " +
                           (std::isfinite(loss_value) ? "the gradient is not finite (norm " + std::to_string(grad_norm) + ")"
                                                      : "the loss is " + std::to_string(loss_value)) +
                           ". The step was not applied; " +
                           (fs::exists(s.path("last.safetensors"))
                                ? "'" + s.path("last.safetensors") + "' is untouched"
                                : std::string("no checkpoint had been written yet")) +
                           ". A lower train.lr usually helps.");
    }
    adam_step(ctx, params, grads, s.optimizer.m, s.optimizer.v, ++s.optimizer.step, adam);
    ctx.finish();
    summary.times.optimizer += seconds_since(t);
    ++summary.times.steps;
    ++s.step;
    saved = false;

    const double step_time = std::chrono::duration<double>(Clock::now() - step_start).count();
    smoothed_step = smoothed_step == 0 ? step_time : 0.9 * smoothed_step + 0.1 * step_time;
    window_loss += loss_value;
    window_time += step_time;
    window_wait += wait;
    ++window_steps;
    StepReport r;
    r.step = s.step;
    r.steps = c.train.steps;
    r.loss = loss_value;
    r.grad_norm = grad_norm;
    r.images_per_s = static_cast<double>(window_steps * B) / window_time;
    r.rays_per_s = r.images_per_s * static_cast<double>(T);
    r.data_wait_share = window_wait / window_time;
    r.eta_s = smoothed_step * static_cast<double>(c.train.steps - s.step);
    if (s.step % c.train.log_every == 0 || s.step == c.train.steps) {
      s.log.append({{"step", s.step},
                    {"loss", window_loss / static_cast<double>(window_steps)},
                    {"grad_norm", grad_norm},
                    {"images_per_s", r.images_per_s},
                    {"rays_per_s", r.rays_per_s},
                    {"data_wait_share", r.data_wait_share},
                    {"epoch", hb.epoch}});
      window_loss = window_time = window_wait = 0;
      window_steps = 0;
    }
    if (s.step % c.train.val_every == 0 || s.step == c.train.steps) {
      const Validation v = validate();
      r.validated = true;
      r.val_loss = v.loss;
      r.val_iou = v.iou;
      summary.last_val_iou = v.iou;
      const bool best = v.iou > s.best_iou;
      if (best) {
        s.best_iou = v.iou;
        s.best_step = s.step;
        s.save_best();
      }
      s.log.append({{"step", s.step}, {"val_loss", v.loss}, {"val_iou", v.iou}, {"best", best}});
      plot_training_curves(s.log.read(), s.path("curves.png"));
    }
    r.best_iou = s.best_iou;
    if (r.validated || s.step % c.train.checkpoint_every == 0 || s.step == c.train.steps) {
      s.save_last();
      saved = true;
    }
    if (report) report(r);
  }
  const RayONet::PartTimes& parts = s.net.part_times();
  summary.times.encoder_forward = parts.encoder_forward;
  summary.times.decoder_forward = parts.decoder_forward;
  summary.times.decoder_backward = parts.decoder_backward;
  summary.times.encoder_backward = parts.encoder_backward;
  s.net.set_timing(false);
  if (!saved && s.step > summary.first_step) {  // stopped between checkpoints
    s.save_last();
    plot_training_curves(s.log.read(), s.path("curves.png"));
  }
  summary.stopped = s.step < c.train.steps;
  summary.last_step = s.step;
  summary.best_iou = s.best_iou;
  summary.best_step = s.best_step;
  return summary;
}

}  // namespace rayonet

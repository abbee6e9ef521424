#include "core/train/trainer.hpp"

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "core/data/scheduler.hpp"
#include "core/io/atomic_file.hpp"
#include "core/model/checkpoint.hpp"
#include "core/model/network_programs.hpp"
#include "core/model/rayonet.hpp"
#include "core/ops/adam.hpp"
#include "core/ops/loss.hpp"
#include "core/ops/pointwise.hpp"
#include "core/ops/reduce.hpp"
#include "core/train/distributed.hpp"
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

// Synchronised batch norm over the ranks of a data-parallel run, timed.
class CommBatchNormSync final : public BatchNormSync {
 public:
  explicit CommBatchNormSync(Communicator& comm) : comm_(comm) {}
  void allreduce_sum(double* values, std::size_t n) override {
    const Clock::time_point t = Clock::now();
    comm_.allreduce_sum(values, n, "allreduce of batch-norm statistics");
    seconds += std::chrono::duration<double>(Clock::now() - t).count();
  }
  double seconds = 0;

 private:
  Communicator& comm_;
};

// Installs a BatchNormSync for a scope (null: none).
class BatchNormSyncScope {
 public:
  explicit BatchNormSyncScope(BatchNormSync* sync) : previous_(set_batchnorm_sync(sync)) {}
  ~BatchNormSyncScope() { set_batchnorm_sync(previous_); }
  BatchNormSyncScope(const BatchNormSyncScope&) = delete;
  BatchNormSyncScope& operator=(const BatchNormSyncScope&) = delete;

 private:
  BatchNormSync* previous_;
};

// Test hooks of the fault handling (tests/mpi/test_distributed.cpp): with N > 1, rank
// RAYONET_TEST_FAULT_RANK (default 1) kills itself (SIGKILL) at the start of step
// RAYONET_TEST_DIE_AT_STEP, or stops answering at step RAYONET_TEST_HANG_AT_STEP.
void test_fault_hooks(const Communicator& comm, std::int64_t step) {
  if (comm.size() < 2) return;
  const char* rank_text = std::getenv("RAYONET_TEST_FAULT_RANK");
  const int rank = rank_text ? std::atoi(rank_text) : 1;
  if (comm.rank() != rank) return;
  const auto at = [&](const char* name) {
    const char* v = std::getenv(name);
    return v != nullptr && std::atoll(v) == step;
  };
  if (at("RAYONET_TEST_DIE_AT_STEP")) {
    std::fprintf(stderr, "rank %d: RAYONET_TEST_DIE_AT_STEP: killing itself at step %lld\n", rank,
                 static_cast<long long>(step));
    std::fflush(stderr);
    std::raise(SIGKILL);
  }
  if (at("RAYONET_TEST_HANG_AT_STEP")) {
    std::fprintf(stderr, "rank %d: RAYONET_TEST_HANG_AT_STEP: hanging at step %lld\n", rank,
                 static_cast<long long>(step));
    std::fflush(stderr);
    for (;;) std::this_thread::sleep_for(std::chrono::hours(1));
  }
}

}  // namespace

struct TrainingRun::State {
  Context& ctx;
  TrainConfig config;
  std::string data_dir, run_dir;
  RayONet net;
  OptimizerState optimizer;
  std::vector<data::DatasetObject> train_objects, val_objects, incomplete;
  MetricsLog log;
  std::int64_t step = 0;
  double best_iou = -1;
  std::int64_t best_step = 0;
  std::shared_ptr<Communicator> comm;
  bool lead = true;  // rank 0: reads the checkpoint it resumes from, writes every file
  bool sync_batchnorm = true;

  State(Context& c, TrainConfig cfg, std::string data, std::string run)
      : ctx(c),
        config(std::move(cfg)),
        data_dir(std::move(data)),
        run_dir(std::move(run)),
        net(c, config.model),
        optimizer(OptimizerState::zeros(c, net.weights())),
        log((fs::path(run_dir) / "log.jsonl").string()) {}

  std::string path(const char* name) const { return (fs::path(run_dir) / name).string(); }

  void broadcast_tensor(const Tensor& t, const char* what) {
    std::vector<float> host = t.to_host(ctx);
    comm->broadcast(host.data(), host.size() * sizeof(float), 0, what);
    ctx.write(t.buffer(), host.data());
  }

  // Everything a step depends on, from rank 0 to the others (start and resume).
  void broadcast_state() {
    ModelWeights& w = net.weights();
    broadcast_tensor(w.flat_params(), "broadcast of the parameters");
    broadcast_tensor(w.flat_stats(), "broadcast of the batch-norm statistics");
    broadcast_tensor(optimizer.m, "broadcast of the Adam state");
    broadcast_tensor(optimizer.v, "broadcast of the Adam state");
    std::vector<std::int64_t> ints = {step, best_step, optimizer.step};
    for (auto& [name, bn] : w.batchnorms()) ints.push_back(bn.num_batches_tracked);
    comm->broadcast(ints.data(), ints.size() * sizeof(std::int64_t), 0, "broadcast of the step counters");
    step = ints[0];
    best_step = ints[1];
    optimizer.step = ints[2];
    std::size_t i = 3;
    for (auto& [name, bn] : w.batchnorms()) bn.num_batches_tracked = ints[i++];
    comm->broadcast(&best_iou, sizeof best_iou, 0, "broadcast of the best IoU");
  }

  // A checkpoint that cannot be written (a full disk) ends the run; the file keeps the
  // previous checkpoint (write_file_atomically).
  void save(const char* name, const CheckpointSaveOptions& o) {
    try {
      save_checkpoint(ctx, path(name), net.weights(), o);
    } catch (const Error& e) {
      throw Error("training stopped at step " + std::to_string(step) + ", its checkpoint could not be written: " +
                  e.what());
    }
  }

  void save_last() {
    CheckpointSaveOptions o;
    o.optimizer = &optimizer;
    o.training_step = step;
    o.metadata = {{"best_val_iou", format_double(best_iou)},
                  {"best_step", std::to_string(best_step)},
                  {"train_config", to_json_text(config)}};
    save("last.safetensors", o);
  }

  void save_best() {
    CheckpointSaveOptions o;
    o.training_step = step;
    o.metadata = {{"val_iou", format_double(best_iou)}, {"train_config", to_json_text(config)}};
    save("best.safetensors", o);
  }
};

TrainingRun::TrainingRun(Context& ctx, TrainConfig config, std::string data_dir, std::string run_dir, TrainStart start) {
  config.validate();
  const std::shared_ptr<Communicator> comm = start.comm ? start.comm : single_process_communicator();
  const bool lead = comm->rank() == 0;
  if (config.train.batch_images % comm->size() != 0)
    throw Error("train.batch_images (" + std::to_string(config.train.batch_images) + ") must divide by the " +
                std::to_string(comm->size()) + " ranks of the data-parallel run");
  if (lead) fs::create_directories(run_dir);
  const std::string last = (fs::path(run_dir) / "last.safetensors").string();
  if (lead)  // a run killed while writing leaves its temporary files
    for (const char* name : {"last.safetensors", "best.safetensors", "log.jsonl", "config.json", "curves.png"})
      remove_interrupted_writes((fs::path(run_dir) / name).string());
  if (!lead) {
    // Rank 0 checks the run folder; a problem there ends the job.
  } else if (start.resume) {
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
  s.comm = comm;
  s.lead = lead;
  s.sync_batchnorm = start.sync_batchnorm;
  const TrainConfig& c = s.config;

  s.train_objects = data::list_split(s.data_dir, "train", {}, &s.incomplete);
  s.val_objects = data::list_split(s.data_dir, "val", {}, &s.incomplete);
  if (c.train.val_images > 0 && static_cast<std::size_t>(c.train.val_images) < s.val_objects.size())
    s.val_objects.resize(static_cast<std::size_t>(c.train.val_images));
  const data::ObjectRays first = data::load_object_rays(s.train_objects.front());
  if (first.samples != c.model.samples)
    throw Error("the dataset has " + std::to_string(first.samples) + " samples per ray, the model " +
                std::to_string(c.model.samples) + " (model.samples)");

  if (start.resume && lead) {
    const CheckpointContents contents = load_checkpoint(ctx, last, s.net.weights(), &s.optimizer);
    s.step = contents.training_step;
    s.best_iou = metadata_double(contents.metadata, "best_val_iou", -1);
    s.best_step = static_cast<std::int64_t>(metadata_double(contents.metadata, "best_step", 0));
    s.log.truncate_after(s.step);
  } else if (!start.resume) {
    s.net.weights().initialize(ctx, c.train.seed);
    if (!start.init_encoder.empty() && lead) load_encoder_init(ctx, start.init_encoder, s.net.weights());
    if (lead) fs::remove(s.log.path());
  }
  if (comm->size() > 1) s.broadcast_state();
  if (lead) write_file_atomically(s.path("config.json"), [&](std::ostream& out) { out << to_json_text(c); });
  ctx.programs().prebuild(training_programs());
}

TrainingRun::~TrainingRun() = default;

std::int64_t TrainingRun::step() const { return state_->step; }
const TrainConfig& TrainingRun::config() const { return state_->config; }
const std::vector<data::DatasetObject>& TrainingRun::incomplete_objects() const { return state_->incomplete; }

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
  // Data parallel: rank r validates objects [r * n / N, (r + 1) * n / N) (each object's view
  // and rays depend on the object alone), and the sums are added up over the ranks.
  const std::size_t n = s.val_objects.size(), R = static_cast<std::size_t>(s.comm->rank()),
                    N = static_cast<std::size_t>(s.comm->size());
  const std::vector<data::DatasetObject> mine(s.val_objects.begin() + static_cast<std::ptrdiff_t>(R * n / N),
                                              s.val_objects.begin() + static_cast<std::ptrdiff_t>((R + 1) * n / N));
  double loss_sum = 0, iou_sum = 0;
  std::int64_t images = 0;
  Tensor loss = Tensor::empty(s.ctx, {1});
  std::optional<data::BatchScheduler> scheduler;
  if (!mine.empty()) scheduler.emplace(mine, o);
  while (std::optional<data::HostBatch> hb = scheduler ? scheduler->next() : std::nullopt) {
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
  if (N > 1) {
    double sums[3] = {loss_sum, iou_sum, static_cast<double>(images)};
    s.comm->allreduce_sum(sums, 3, "allreduce of the validation sums");
    loss_sum = sums[0];
    iou_sum = sums[1];
    images = static_cast<std::int64_t>(std::llround(sums[2]));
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
  Communicator& comm = *s.comm;
  const int ranks = comm.size();
  if (ranks > 1) {  // this rank's share of every global batch
    o.shard_images = c.train.batch_images / ranks;
    o.shard_begin = comm.rank() * o.shard_images;
  }
  data::BatchScheduler scheduler(s.train_objects, o);
  CommBatchNormSync bn_sync(comm);
  BatchNormSync* const sync = ranks > 1 && s.sync_batchnorm ? &bn_sync : nullptr;
  // Gradient averaging: buckets of 4 Mi floats (16 MB), each summed while the next is read back.
  constexpr std::size_t kBucket = std::size_t(1) << 22;
  bool stop_all = false;  // data parallel: some rank was asked to stop (agreed on every step)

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
  while (s.step < c.train.steps && !stop_all && !(ranks == 1 && stop && stop->load())) {
    test_fault_hooks(comm, s.step + 1);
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

    BatchNormSyncScope sync_scope(sync);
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

    // Data parallel: each rank's loss averages over its own rays (a 1/N share of the global
    // batch's), so the global-batch gradient is the mean of the ranks' gradients (with
    // synchronised BN too: its backward sums the statistics path over all ranks).
    double loss_value = loss.to_host(ctx)[0];
    if (ranks > 1) {
      comm.allreduce_sum_buckets(
          static_cast<std::size_t>(n_params), kBucket,
          [&](std::size_t off, std::size_t count, float* dst) { ctx.read(grads.buffer().slice(off, count), dst); },
          [&](std::size_t off, std::size_t count, const float* src) {
            ctx.write(grads.buffer().slice(off, count), src);
          },
          "allreduce of the gradients");
      scale_forward(ctx, grads, 1.0f / static_cast<float>(ranks), grads);
      double small[2] = {loss_value, stop && stop->load() ? 1.0 : 0.0};
      comm.allreduce_sum(small, 2, "allreduce of the loss");
      loss_value = small[0] / ranks;
      stop_all = small[1] > 0;
      ctx.finish();
      summary.times.allreduce += seconds_since(t);
    }

    // A non-finite value anywhere in the gradient makes its sum or sum of squares non-finite.
    channel_sums(ctx, grads_rows, grads_rows, zero, rows_layout(grads_rows), grad_sum, grad_sq);
    double grad_total = 0, grad_squares = 0;
    for (float v : grad_sum.to_host(ctx)) grad_total += v;
    for (float v : grad_sq.to_host(ctx)) grad_squares += v;
    const double grad_norm = std::sqrt(grad_squares);
    summary.times.check += seconds_since(t);
    if (!std::isfinite(loss_value) || !std::isfinite(grad_norm) || !std::isfinite(grad_total)) {
      if (s.lead)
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
    r.images_per_s = static_cast<double>(window_steps * B * ranks) / window_time;
    r.rays_per_s = r.images_per_s * static_cast<double>(T);
    r.data_wait_share = window_wait / window_time;
    r.eta_s = smoothed_step * static_cast<double>(c.train.steps - s.step);
    if (s.lead && (s.step % c.train.log_every == 0 || s.step == c.train.steps)) {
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
        if (s.lead) s.save_best();
      }
      if (s.lead) {
        s.log.append({{"step", s.step}, {"val_loss", v.loss}, {"val_iou", v.iou}, {"best", best}});
        plot_training_curves(s.log.read(), s.path("curves.png"));
      }
    }
    r.best_iou = s.best_iou;
    if (r.validated || s.step % c.train.checkpoint_every == 0 || s.step == c.train.steps) {
      if (s.lead) s.save_last();
      saved = true;
    }
    if (report) report(r);
  }
  const RayONet::PartTimes& parts = s.net.part_times();
  summary.times.encoder_forward = parts.encoder_forward;
  summary.times.decoder_forward = parts.decoder_forward;
  summary.times.decoder_backward = parts.decoder_backward;
  summary.times.encoder_backward = parts.encoder_backward;
  summary.times.batchnorm_sync = bn_sync.seconds;
  s.net.set_timing(false);
  if (!saved && s.step > summary.first_step && s.lead) {  // stopped between checkpoints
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

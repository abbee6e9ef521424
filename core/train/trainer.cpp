#include "core/train/trainer.hpp"

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "core/io/atomic_file.hpp"
#include "core/model/network_programs.hpp"
#include "core/train/after_step.hpp"
#include "core/train/plot.hpp"
#include "core/train/step_phases.hpp"
#include "core/train/training_state.hpp"
#include "core/train/validation.hpp"

namespace rayonet {

namespace fs = std::filesystem;

namespace {

double metadata_double(const std::map<std::string, std::string>& m, const std::string& key, double fallback) {
  const auto it = m.find(key);
  return it == m.end() ? fallback : std::stod(it->second);
}

// Synchronised batch norm over the ranks of a data-parallel run, timed.
class CommBatchNormSync final : public BatchNormSync {
 public:
  explicit CommBatchNormSync(Communicator& comm) : comm_(comm) {}
  void allreduce_sum(double* values, std::size_t n) override {
    const auto t = std::chrono::steady_clock::now();
    comm_.allreduce_sum(values, n, "allreduce of batch-norm statistics");
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  }
  double seconds = 0;

 private:
  Communicator& comm_;
};

// The network's batch norms synchronised through sync for a scope (null: per rank).
class BatchNormSyncScope {
 public:
  BatchNormSyncScope(RayONet& net, BatchNormSync* sync) : net_(net) { net_.set_batchnorm_sync(sync); }
  ~BatchNormSyncScope() { net_.set_batchnorm_sync(nullptr); }
  BatchNormSyncScope(const BatchNormSyncScope&) = delete;
  BatchNormSyncScope& operator=(const BatchNormSyncScope&) = delete;

 private:
  RayONet& net_;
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

data::SchedulerOptions train_scheduler_options(const TrainingState& s) {
  const TrainConfig& c = s.config;
  data::SchedulerOptions o = s.scheduler_options(c.train.batch_images, c.train.rays_per_image, true);
  o.first_batch = s.step;  // step k (from 1) trains on stream batch k - 1
  o.color_jitter = c.train.color_jitter;
  if (const int ranks = s.comm->size(); ranks > 1) {  // this rank's share of every global batch
    o.shard_images = c.train.batch_images / ranks;
    o.shard_begin = s.comm->rank() * o.shard_images;
  }
  return o;
}

}  // namespace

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
  state_ = std::make_unique<TrainingState>(ctx, std::move(config), std::move(data_dir), run_dir);
  TrainingState& s = *state_;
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
  ctx.programs().prebuild(training_programs(ctx.profile()));
}

TrainingRun::~TrainingRun() = default;

std::int64_t TrainingRun::step() const { return state_->step; }
const TrainConfig& TrainingRun::config() const { return state_->config; }
const std::vector<data::DatasetObject>& TrainingRun::incomplete_objects() const { return state_->incomplete; }

TrainingRun::Validation TrainingRun::validate() { return validate_run(*state_); }

TrainSummary TrainingRun::run(const std::function<void(const StepReport&)>& report, const std::atomic<bool>* stop) {
  TrainingState& s = *state_;
  const std::int64_t steps = s.config.train.steps;
  TrainSummary summary;
  summary.first_step = s.step;
  if (s.step < steps) {
    Communicator& comm = *s.comm;
    data::BatchScheduler scheduler(s.train_objects, train_scheduler_options(s));
    CommBatchNormSync bn_sync(comm);
    const BatchNormSyncScope sync_scope(s.net, comm.size() > 1 && s.sync_batchnorm ? &bn_sync : nullptr);
    const Tensor& grads = s.net.weights().flat_grads();
    LocalStep local(s.ctx);
    GradientReduce reduce(s.ctx, comm, grads);
    GradientCheck check(s.ctx, grads);
    AdamConfig adam;
    adam.lr = s.config.train.lr;
    AfterStep after(s, summary);
    const auto stop_requested = [&] { return stop != nullptr && stop->load(); };
    bool stop_all = false;  // data parallel: some rank was asked to stop (agreed on every step)
    s.net.set_timing(true);
    while (s.step < steps && !stop_all && !(comm.size() == 1 && stop_requested())) {
      test_fault_hooks(comm, s.step + 1);
      PhaseClock clock;
      const data::HostBatch batch = *scheduler.next();
      const double wait = clock.lap();
      summary.times.data_wait += wait;
      const double local_loss = local.run(s.net, batch, summary.times, clock);
      const GradientReduce::Result reduced = reduce.run(local_loss, stop_requested(), summary.times, clock);
      stop_all = reduced.stop;
      const double grad_norm = check.run(s, reduced.loss, summary.times, clock);
      apply_adam(s, adam, summary.times, clock);
      const StepReport r = after.run({reduced.loss, grad_norm, clock.since_start(), wait, batch.images, batch.rays,
                                      batch.epoch});
      if (report) report(r);
    }
    const RayONet::PartTimes& parts = s.net.part_times();
    summary.times.encoder_forward = parts.encoder_forward;
    summary.times.decoder_forward = parts.decoder_forward;
    summary.times.decoder_backward = parts.decoder_backward;
    summary.times.encoder_backward = parts.encoder_backward;
    summary.times.batchnorm_sync = bn_sync.seconds;
    s.net.set_timing(false);
    if (!after.saved() && s.step > summary.first_step && s.lead) {  // stopped between checkpoints
      s.save_last();
      plot_training_curves(s.log.read(), s.path("curves.png"));
    }
  }
  summary.stopped = s.step < steps;
  summary.last_step = s.step;
  summary.best_iou = s.best_iou;
  summary.best_step = s.best_step;
  return summary;
}

}  // namespace rayonet

// The public Trainer of include/rayonet/rayonet.hpp over core/train: the one path of
// `rayonet train` and of outside users, one process or a data-parallel job.
#include <filesystem>

#include "core/train/distributed.hpp"
#include "core/train/rank_setup.hpp"
#include "core/train/trainer.hpp"
#include "rayonet/rayonet.hpp"

namespace rayonet {

namespace {

TrainTimes public_times(const StepTimes& t) {
  TrainTimes p;
  p.data_wait = t.data_wait;
  p.upload = t.upload;
  p.forward = t.forward;
  p.loss = t.loss;
  p.backward = t.backward;
  p.check = t.check;
  p.optimizer = t.optimizer;
  p.allreduce = t.allreduce;
  p.batchnorm_sync = t.batchnorm_sync;
  p.encoder_forward = t.encoder_forward;
  p.decoder_forward = t.decoder_forward;
  p.decoder_backward = t.decoder_backward;
  p.encoder_backward = t.encoder_backward;
  p.steps = t.steps;
  return p;
}

TrainProgress public_progress(const StepReport& r) {
  TrainProgress p;
  p.step = r.step;
  p.steps = r.steps;
  p.loss = r.loss;
  p.grad_norm = r.grad_norm;
  p.images_per_s = r.images_per_s;
  p.rays_per_s = r.rays_per_s;
  p.data_wait_share = r.data_wait_share;
  p.eta_s = r.eta_s;
  p.validated = r.validated;
  p.val_loss = r.val_loss;
  p.val_iou = r.val_iou;
  p.best_val_iou = r.best_iou;
  return p;
}

}  // namespace

struct Trainer::Impl {
  Impl(const std::string& data_dir, const std::string& run_dir, const TrainerOptions& o)
      : comm(make_communicator(o.mpi_timeout_s)), run(run_dir) {
    run_or_end_job(*comm, [&] {
      const TrainConfig config =
          shared_config(*comm, [&] { return resolve_train_config(o.config_path, run_dir, o.resume, o.overrides); });
      ctx = std::make_unique<Context>(rank_device(o.device, *comm));
      TrainStart start;
      start.resume = o.resume;
      start.init_encoder = o.init_encoder;
      start.comm = comm->size() > 1 ? comm : nullptr;
      start.sync_batchnorm = o.sync_batchnorm;
      trainer = std::make_unique<TrainingRun>(*ctx, config, data_dir, run_dir, start);
    });
    info.rank = comm->rank();
    info.ranks = comm->size();
    info.device_name = ctx->device().name;
    info.first_step = trainer->step();
    const TrainOptions& t = trainer->config().train;
    info.steps = t.steps;
    info.batch_images = t.batch_images;
    info.rays_per_image = t.rays_per_image;
    info.lr = t.lr;
    for (const data::DatasetObject& object : trainer->incomplete_objects())
      info.incomplete_objects.push_back(object.category + "/" + object.model);
  }

  std::shared_ptr<Communicator> comm;
  std::string run;
  std::unique_ptr<Context> ctx;
  std::unique_ptr<TrainingRun> trainer;  // uses ctx, so it comes after it
  TrainerInfo info;
  TrainResult result;
};

Trainer::Trainer(const std::string& data_dir, const std::string& run_dir, const TrainerOptions& options)
    : impl_(std::make_unique<Impl>(data_dir, run_dir, options)) {}
Trainer::Trainer(const std::string& data_dir, const std::string& run_dir, const std::string& config_path,
                 const std::vector<std::string>& overrides, bool resume, const std::string& device)
    : Trainer(data_dir, run_dir, [&] {
        TrainerOptions o;
        o.config_path = config_path;
        o.overrides = overrides;
        o.resume = resume;
        o.device = device;
        return o;
      }()) {}
Trainer::~Trainer() = default;
Trainer::Trainer(Trainer&&) noexcept = default;
Trainer& Trainer::operator=(Trainer&&) noexcept = default;

std::int64_t Trainer::step() const { return impl_->trainer->step(); }
const TrainerInfo& Trainer::info() const { return impl_->info; }
const TrainResult& Trainer::result() const { return impl_->result; }

double Trainer::train(const TrainCallback& progress, const std::atomic<bool>* stop) {
  Communicator& comm = *impl_->comm;
  TrainSummary s;
  run_or_end_job(comm, [&] {
    s = impl_->trainer->run(
        [&](const StepReport& r) {
          if (progress) progress(public_progress(r));
        },
        stop);
    if (comm.size() > 1) comm.barrier("barrier at the end of training");
  });
  TrainResult& r = impl_->result;
  r.last_step = s.last_step;
  r.stopped = s.stopped;
  r.best_val_iou = s.best_iou;
  r.best_step = s.best_step;
  r.times = public_times(s.times);
  return s.best_iou;
}

std::string Trainer::best_checkpoint() const { return (std::filesystem::path(impl_->run) / "best.safetensors").string(); }

}  // namespace rayonet

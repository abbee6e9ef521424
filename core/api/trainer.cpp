// The public Trainer of include/rayonet/rayonet.hpp over core/train/trainer.
#include <filesystem>

#include "core/train/trainer.hpp"
#include "rayonet/rayonet.hpp"

namespace rayonet {

struct Trainer::Impl {
  Impl(const std::string& data_dir, const std::string& run_dir, const std::string& config_path,
       const std::vector<std::string>& overrides, bool resume, const std::string& device)
      : ctx(device),
        run(run_dir),
        trainer(ctx, resolve_train_config(config_path, run_dir, resume, overrides), data_dir, run_dir,
                TrainStart{resume, "", nullptr, true}) {}

  Context ctx;
  std::string run;
  TrainingRun trainer;  // uses ctx, so it comes after it
};

Trainer::Trainer(const std::string& data_dir, const std::string& run_dir, const std::string& config_path,
                 const std::vector<std::string>& overrides, bool resume, const std::string& device)
    : impl_(std::make_unique<Impl>(data_dir, run_dir, config_path, overrides, resume, device)) {}
Trainer::~Trainer() = default;
Trainer::Trainer(Trainer&&) noexcept = default;
Trainer& Trainer::operator=(Trainer&&) noexcept = default;

std::int64_t Trainer::step() const { return impl_->trainer.step(); }

double Trainer::train(const TrainCallback& progress) {
  const TrainSummary s = impl_->trainer.run([&](const StepReport& r) {
    if (!progress) return;
    TrainProgress p;
    p.step = r.step;
    p.steps = r.steps;
    p.loss = r.loss;
    p.images_per_s = r.images_per_s;
    p.eta_s = r.eta_s;
    p.validated = r.validated;
    p.val_iou = r.val_iou;
    p.best_val_iou = r.best_iou;
    progress(p);
  });
  return s.best_iou;
}

std::string Trainer::best_checkpoint() const { return (std::filesystem::path(impl_->run) / "best.safetensors").string(); }

}  // namespace rayonet

#include "core/train/training_state.hpp"

#include <filesystem>
#include <sstream>

namespace rayonet {

namespace fs = std::filesystem;

namespace {

std::string format_double(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

}  // namespace

TrainingState::TrainingState(Context& c, TrainConfig cfg, std::string data, std::string run)
    : ctx(c),
      config(std::move(cfg)),
      data_dir(std::move(data)),
      run_dir(std::move(run)),
      net(c, config.model),
      optimizer(OptimizerState::zeros(c, net.weights())),
      log((fs::path(run_dir) / "log.jsonl").string()) {}

std::string TrainingState::path(const char* name) const { return (fs::path(run_dir) / name).string(); }

void TrainingState::broadcast_tensor(const Tensor& t, const char* what) {
  std::vector<float> host = t.to_host(ctx);
  comm->broadcast(host.data(), host.size() * sizeof(float), 0, what);
  ctx.write(t.buffer(), host.data());
}

void TrainingState::broadcast_state() {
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
void TrainingState::save(const char* name, const CheckpointSaveOptions& o) {
  try {
    save_checkpoint(ctx, path(name), net.weights(), o);
  } catch (const Error& e) {
    throw Error("training stopped at step " + std::to_string(step) + ", its checkpoint could not be written: " +
                e.what());
  }
}

void TrainingState::save_last() {
  CheckpointSaveOptions o;
  o.optimizer = &optimizer;
  o.training_step = step;
  o.metadata = {{"best_val_iou", format_double(best_iou)},
                {"best_step", std::to_string(best_step)},
                {"train_config", to_json_text(config)}};
  save("last.safetensors", o);
}

void TrainingState::save_best() {
  CheckpointSaveOptions o;
  o.training_step = step;
  o.metadata = {{"val_iou", format_double(best_iou)}, {"train_config", to_json_text(config)}};
  save("best.safetensors", o);
}

data::SchedulerOptions TrainingState::scheduler_options(int batch_images, int rays_per_image, bool train) const {
  data::SchedulerOptions o;
  o.batch_images = batch_images;
  o.rays_per_image = rays_per_image;
  o.image_size = config.model.image_size;
  o.seed = config.train.seed;
  o.train = train;
  o.workers = config.train.workers;
  return o;
}

}  // namespace rayonet

// What a training run carries from step to step (core/train/trainer.hpp): the network, the
// Adam state, the data splits, the log, the counters that a checkpoint saves, and the ranks
// of a data-parallel run; with the checkpoint writes and the start-of-run broadcast.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/data/dataset.hpp"
#include "core/data/scheduler.hpp"
#include "core/model/checkpoint.hpp"
#include "core/model/rayonet.hpp"
#include "core/train/distributed.hpp"
#include "core/train/metrics_log.hpp"
#include "core/train/train_config.hpp"

namespace rayonet {

struct TrainingState {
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

  TrainingState(Context& c, TrainConfig cfg, std::string data, std::string run);

  std::string path(const char* name) const;

  // Everything a step depends on, from rank 0 to the others (start and resume).
  void broadcast_state();

  // last.safetensors: weights, BN statistics, Adam state, step, best IoU so far.
  void save_last();
  // best.safetensors: the weights of the best validation IoU.
  void save_best();

  // The loader settings the config gives every scheduler (image size, seed, workers), with
  // the batch shape and mode of this one.
  data::SchedulerOptions scheduler_options(int batch_images, int rays_per_image, bool train) const;

 private:
  void broadcast_tensor(const Tensor& t, const char* what);
  void save(const char* name, const CheckpointSaveOptions& o);
};

}  // namespace rayonet

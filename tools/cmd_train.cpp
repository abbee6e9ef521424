// rayonet train --data DIR --out RUN_DIR [--config FILE] [--resume] [--init-encoder FILE]
//   [--steps N] [--batch B] [--rays T] [--lr LR] [--val-every N] [--val-images N] [--seed S]
//   [--workers N] [--set section.key=value ...] [--batchnorm sync|rank] [--mpi-timeout S]:
//   trains Ray-ONet through the public Trainer (include/rayonet/rayonet.hpp); under
//   `mpirun -np N`, data parallel over N ranks, one OpenCL device each. This file parses the
//   flags into TrainerOptions and shows the progress.
#include <csignal>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>

#include "rayonet/rayonet.hpp"
#include "runtime/error.hpp"
#include "tools/commands.hpp"
#include "tools/progress.hpp"

namespace rayonet::tools {

namespace {

struct TrainArgs {
  std::string data, out, config, init_encoder;
  bool resume = false;
  std::optional<std::int64_t> steps;
  std::optional<int> batch, rays, val_every, val_images, workers;
  std::optional<double> lr;
  std::optional<std::uint64_t> seed;
  std::vector<std::string> overrides;
  std::string batchnorm = "sync";
  double mpi_timeout = 300;
};

std::atomic<bool> g_stop{false};

extern "C" void request_stop(int) {
  g_stop = true;
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the process at once
}

// The flags are overrides like --set ones, applied first.
std::vector<std::string> config_overrides(const TrainArgs& a) {
  std::vector<std::string> o;
  const auto add = [&](const char* key, const auto& value) {
    if (value) o.push_back(std::string("train.") + key + "=" + nlohmann::json(*value).dump());
  };
  add("steps", a.steps);
  add("batch_images", a.batch);
  add("rays_per_image", a.rays);
  add("val_every", a.val_every);
  add("val_images", a.val_images);
  add("workers", a.workers);
  add("lr", a.lr);
  add("seed", a.seed);
  o.insert(o.end(), a.overrides.begin(), a.overrides.end());
  return o;
}

TrainerOptions trainer_options(const GlobalOptions& global, const TrainArgs& a) {
  TrainerOptions o;
  o.config_path = a.config;
  o.overrides = config_overrides(a);
  o.resume = a.resume;
  o.device = global.device;
  o.init_encoder = a.init_encoder;
  o.sync_batchnorm = a.batchnorm == "sync";
  o.mpi_timeout_s = a.mpi_timeout;
  return o;
}

void print_start(const TrainerInfo& i, const TrainArgs& args) {
  const bool lead = i.rank == 0;
  if (lead && !i.incomplete_objects.empty()) {
    std::fprintf(stderr, "skipping %zu object(s) listed without their done marker (unfinished prepare):",
                 i.incomplete_objects.size());
    for (std::size_t k = 0; k < i.incomplete_objects.size() && k < 5; ++k)
      std::fprintf(stderr, " %s", i.incomplete_objects[k].c_str());
    std::fprintf(stderr, "%s\n", i.incomplete_objects.size() > 5 ? " ..." : "");
  }
  if (i.ranks > 1)
    std::fprintf(stderr, "rank %d of %d on %s: images [%d, %d) of each batch\n", i.rank, i.ranks, i.device_name.c_str(),
                 i.rank * i.batch_images / i.ranks, (i.rank + 1) * i.batch_images / i.ranks);
  if (lead)
    std::fprintf(stderr, "%s %s on %s%s: steps %lld..%lld, batch %d x %d rays, lr %g; run folder %s\n",
                 args.resume ? "resuming" : "training", "Ray-ONet", i.device_name.c_str(),
                 i.ranks > 1 ? (" and " + std::to_string(i.ranks - 1) + " more ranks (batch norm " + args.batchnorm +
                                ")").c_str()
                             : "",
                 static_cast<long long>(i.first_step + 1), static_cast<long long>(i.steps), i.batch_images,
                 i.rays_per_image, i.lr, args.out.c_str());
}

void print_times(const TrainTimes& t, int ranks) {
  if (t.steps == 0) return;
  const double n = static_cast<double>(t.steps);
  std::fprintf(stderr,
               "per step: data wait %.3fs, upload %.3fs, forward %.3fs, loss %.3fs, backward %.3fs, checks %.3fs, "
               "Adam %.3fs\n",
               t.data_wait / n, t.upload / n, t.forward / n, t.loss / n, t.backward / n, t.check / n, t.optimizer / n);
  std::fprintf(stderr, "  forward = encoder %.3fs + mixer/decoder %.3fs; backward = mixer/decoder %.3fs + encoder %.3fs\n",
               t.encoder_forward / n, t.decoder_forward / n, t.decoder_backward / n, t.encoder_backward / n);
  if (ranks > 1)
    std::fprintf(stderr, "  %d ranks: gradient allreduce %.3fs, batch-norm statistics allreduces %.3fs (in forward "
                 "and backward)\n", ranks, t.allreduce / n, t.batchnorm_sync / n);
}

void run_train(const GlobalOptions& global, const TrainArgs& args) {
  Trainer trainer(args.data, args.out, trainer_options(global, args));
  const TrainerInfo& info = trainer.info();
  const bool lead = info.rank == 0;
  print_start(info, args);
  std::signal(SIGINT, request_stop);
  ProgressBar bar("train", info.steps - info.first_step);
  trainer.train(
      [&](const TrainProgress& p) {
        if (!lead) return;
        char status[256];
        std::snprintf(status, sizeof status, "step %lld loss %.4f  %.2f img/s %.0f rays/s  data wait %.0f%%%s",
                      static_cast<long long>(p.step), p.loss, p.images_per_s, p.rays_per_s, 100 * p.data_wait_share,
                      p.best_val_iou >= 0 ? ("  best val IoU " + std::to_string(p.best_val_iou).substr(0, 5)).c_str()
                                          : "");
        bar.update(p.step - info.first_step, status);
        if (p.validated)
          std::fprintf(stderr, "\nstep %lld: val loss %.4f, val IoU %.4f (best %.4f)\n", static_cast<long long>(p.step),
                       p.val_loss, p.val_iou, p.best_val_iou);
      },
      &g_stop);
  std::signal(SIGINT, SIG_DFL);
  if (!lead) return;
  const TrainResult& r = trainer.result();
  print_times(r.times, info.ranks);
  std::printf("%s at step %lld; best val IoU %.4f at step %lld; checkpoints in %s\n",
              r.stopped ? "stopped" : "finished", static_cast<long long>(r.last_step), r.best_val_iou,
              static_cast<long long>(r.best_step), args.out.c_str());
  if (r.stopped) throw Error("interrupted at step " + std::to_string(r.last_step) +
                             "; last.safetensors holds it: continue with --resume");
}

}  // namespace

void add_train_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd = app.add_subcommand("train", "Train Ray-ONet on a prepared dataset (see `rayonet prepare`)");
  auto a = std::make_shared<TrainArgs>();
  cmd->add_option("--data", a->data, "Prepared dataset folder")->required();
  cmd->add_option("--out", a->out, "Run folder: config, checkpoints, log, curves")->required();
  cmd->add_option("--config", a->config, "JSON config {\"model\": {...}, \"train\": {...}} (default: SPEC values)");
  cmd->add_flag("--resume", a->resume, "Continue the run in --out from its last.safetensors, exactly");
  cmd->add_option("--init-encoder", a->init_encoder,
                  "ResNet-18 weights converted by rayonet import --encoder-init");
  cmd->add_option("--steps", a->steps, "Total optimiser steps (train.steps)");
  cmd->add_option("--batch", a->batch, "Images per step (train.batch_images)");
  cmd->add_option("--rays", a->rays, "Rays per image (train.rays_per_image)");
  cmd->add_option("--lr", a->lr, "Adam learning rate (train.lr)");
  cmd->add_option("--val-every", a->val_every, "Validate every N steps (train.val_every)");
  cmd->add_option("--val-images", a->val_images, "Validate on the first N val objects, 0 = all (train.val_images)");
  cmd->add_option("--seed", a->seed, "Seed of the initialisation and the data stream (train.seed)");
  cmd->add_option("--workers", a->workers, "Data loader threads (train.workers)");
  cmd->add_option("--set", a->overrides, "Override any config value: section.key=value, e.g. model.image_size=128");
  cmd->add_option("--batchnorm", a->batchnorm,
                  "With mpirun -np N: batch-norm statistics over the global batch (sync, the same as one process) "
                  "or over each rank's share (rank)")
      ->check(CLI::IsMember({"sync", "rank"}));
  cmd->add_option("--mpi-timeout", a->mpi_timeout,
                  "With mpirun: end the job when one collective has waited this many seconds (a rank died or "
                  "hangs); 0: wait forever");
  cmd->callback([&global, a] { run_train(global, *a); });
}

}  // namespace rayonet::tools

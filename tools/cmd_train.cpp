// rayonet train --data DIR --out RUN_DIR [--config FILE] [--resume] [--init-encoder FILE]
//   [--steps N] [--batch B] [--rays T] [--lr LR] [--val-every N] [--val-images N] [--seed S]
//   [--workers N] [--set section.key=value ...] [--batchnorm sync|rank] [--mpi-timeout S]:
//   trains Ray-ONet (core/train/trainer.hpp); under `mpirun -np N`, data parallel over N
//   ranks, one OpenCL device each (core/train/distributed.hpp).
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <optional>

#include "core/train/distributed.hpp"
#include "core/train/trainer.hpp"
#include "runtime/device.hpp"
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
TrainConfig resolve_config(const TrainArgs& a) {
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
  return resolve_train_config(a.config, a.out, a.resume, o);
}

// The device of this rank: --device (a comma-separated list: the local rank's entry), else
// RAYONET_DEVICE, else with several ranks the local rank's GPU (CPU where there is none),
// round robin; with one rank, the default device.
std::string rank_device(const GlobalOptions& global, const Communicator& comm) {
  std::string selector = global.device;
  if (selector.find(',') != std::string::npos) {
    std::vector<std::string> parts;
    for (std::size_t at = 0;;) {
      const std::size_t comma = selector.find(',', at);
      parts.push_back(selector.substr(at, comma == std::string::npos ? std::string::npos : comma - at));
      if (comma == std::string::npos) break;
      at = comma + 1;
    }
    return parts[static_cast<std::size_t>(comm.local_rank()) % parts.size()];
  }
  const char* env = std::getenv("RAYONET_DEVICE");
  if (!selector.empty() || (env && *env) || comm.size() == 1) return selector;
  std::vector<DeviceInfo> gpus, cpus;
  for (const DeviceInfo& d : list_devices()) (d.is_gpu ? gpus : cpus).push_back(d);
  const std::vector<DeviceInfo>& pool = gpus.empty() ? cpus : gpus;
  if (pool.empty()) return selector;
  return std::to_string(pool[static_cast<std::size_t>(comm.local_rank()) % pool.size()].index);
}

void run_train(const GlobalOptions& global, const TrainArgs& args, Communicator& comm,
               const std::shared_ptr<Communicator>& comm_ptr) {
  const bool lead = comm.rank() == 0;
  // Rank 0 resolves the config (a resumed run's config.json need not be readable elsewhere)
  // and sends it to the others.
  TrainConfig config;
  if (comm.size() == 1) {
    config = resolve_config(args);
  } else {
    std::string text = lead ? to_json_text(resolve_config(args)) : std::string();
    std::uint64_t length = text.size();
    comm.broadcast(&length, sizeof length, 0, "broadcast of the config");
    text.resize(static_cast<std::size_t>(length));
    comm.broadcast(text.data(), text.size(), 0, "broadcast of the config");
    config = train_config_from_json_text(text, "rank 0's config");
  }
  Context ctx(rank_device(global, comm));
  TrainStart start;
  start.resume = args.resume;
  start.init_encoder = args.init_encoder;
  start.comm = comm_ptr;
  start.sync_batchnorm = args.batchnorm == "sync";
  TrainingRun trainer(ctx, config, args.data, args.out, start);
  const std::int64_t first = trainer.step(), steps = config.train.steps;
  if (lead && !trainer.incomplete_objects().empty()) {
    const auto& skipped = trainer.incomplete_objects();
    std::fprintf(stderr, "skipping %zu object(s) listed without their done marker (unfinished prepare):",
                 skipped.size());
    for (std::size_t i = 0; i < skipped.size() && i < 5; ++i)
      std::fprintf(stderr, " %s/%s", skipped[i].category.c_str(), skipped[i].model.c_str());
    std::fprintf(stderr, "%s\n", skipped.size() > 5 ? " ..." : "");
  }
  if (comm.size() > 1)
    std::fprintf(stderr, "rank %d of %d on %s: images [%d, %d) of each batch\n", comm.rank(), comm.size(),
                 ctx.device().name.c_str(), comm.rank() * config.train.batch_images / comm.size(),
                 (comm.rank() + 1) * config.train.batch_images / comm.size());
  if (lead)
    std::fprintf(stderr, "%s %s on %s%s: steps %lld..%lld, batch %d x %d rays, lr %g; run folder %s\n",
                 args.resume ? "resuming" : "training", "Ray-ONet", ctx.device().name.c_str(),
                 comm.size() > 1 ? (" and " + std::to_string(comm.size() - 1) + " more ranks (batch norm " +
                                    args.batchnorm + ")").c_str()
                                 : "",
                 static_cast<long long>(first + 1), static_cast<long long>(steps), config.train.batch_images,
                 config.train.rays_per_image, config.train.lr, args.out.c_str());
  std::signal(SIGINT, request_stop);
  ProgressBar bar("train", steps - first);
  const TrainSummary summary = trainer.run(
      [&](const StepReport& r) {
        if (!lead) return;
        char status[256];
        std::snprintf(status, sizeof status, "step %lld loss %.4f  %.2f img/s %.0f rays/s  data wait %.0f%%%s",
                      static_cast<long long>(r.step), r.loss, r.images_per_s, r.rays_per_s, 100 * r.data_wait_share,
                      r.best_iou >= 0 ? ("  best val IoU " + std::to_string(r.best_iou).substr(0, 5)).c_str() : "");
        bar.update(r.step - first, status);
        if (r.validated)
          std::fprintf(stderr, "\nstep %lld: val loss %.4f, val IoU %.4f (best %.4f)\n", static_cast<long long>(r.step),
                       r.val_loss, r.val_iou, r.best_iou);
      },
      &g_stop);
  std::signal(SIGINT, SIG_DFL);
  const StepTimes& t = summary.times;
  if (!lead) return;
  if (t.steps > 0) {
    const double n = static_cast<double>(t.steps);
    std::fprintf(stderr,
                 "per step: data wait %.3fs, upload %.3fs, forward %.3fs, loss %.3fs, backward %.3fs, checks %.3fs, "
                 "Adam %.3fs\n",
                 t.data_wait / n, t.upload / n, t.forward / n, t.loss / n, t.backward / n, t.check / n,
                 t.optimizer / n);
    std::fprintf(stderr, "  forward = encoder %.3fs + mixer/decoder %.3fs; backward = mixer/decoder %.3fs + encoder %.3fs\n",
                 t.encoder_forward / n, t.decoder_forward / n, t.decoder_backward / n, t.encoder_backward / n);
    if (comm.size() > 1)
      std::fprintf(stderr, "  %d ranks: gradient allreduce %.3fs, batch-norm statistics allreduces %.3fs (in forward "
                   "and backward)\n", comm.size(), t.allreduce / n, t.batchnorm_sync / n);
  }
  std::printf("%s at step %lld; best val IoU %.4f at step %lld; checkpoints in %s\n",
              summary.stopped ? "stopped" : "finished", static_cast<long long>(summary.last_step), summary.best_iou,
              static_cast<long long>(summary.best_step), args.out.c_str());
  if (summary.stopped) throw Error("interrupted at step " + std::to_string(summary.last_step) +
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
  cmd->callback([&global, a] {
    const std::shared_ptr<Communicator> comm = make_communicator(a->mpi_timeout);
    if (comm->size() == 1) return run_train(global, *a, *comm, nullptr);
    try {
      run_train(global, *a, *comm, comm);
      comm->barrier("barrier at the end of training");
    } catch (const std::exception& e) {
      // The other ranks would wait for this one in their next collective: end the job.
      std::fprintf(stderr, "\nrayonet train: rank %d of %d: %s\nrayonet train: ending all %d ranks\n", comm->rank(),
                   comm->size(), e.what(), comm->size());
      comm->abort(1);
    }
  });
}

}  // namespace rayonet::tools

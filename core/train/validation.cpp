#include "core/train/validation.hpp"

#include <cmath>
#include <optional>

#include "core/data/scheduler.hpp"
#include "core/ops/loss.hpp"

namespace rayonet {

TrainingRun::Validation validate_run(TrainingState& s) {
  const TrainConfig& c = s.config;
  const data::SchedulerOptions o = s.scheduler_options(c.train.val_batch_images, c.train.val_rays_per_image, false);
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

}  // namespace rayonet

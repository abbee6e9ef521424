#include "core/model/rayonet.hpp"

#include <chrono>

#include "core/ops/normalize.hpp"

namespace rayonet {

std::int64_t RayBatch::rays_per_image() const {
  const std::int64_t b = images();
  return b == 0 ? 0 : points.dim(0) / b;
}

RayBatch RayBatch::from_host(Context& ctx, std::int64_t image_size, const std::vector<float>& image,
                             const std::vector<float>& points, const std::vector<float>& scales) {
  const auto b = static_cast<std::int64_t>(scales.size());
  if (b == 0) throw Error("RayBatch: no images");
  if (static_cast<std::int64_t>(image.size()) != b * 3 * image_size * image_size)
    throw Error("RayBatch: " + std::to_string(image.size()) + " image values for " + std::to_string(b) + " images of " +
                std::to_string(image_size) + "x" + std::to_string(image_size));
  if (points.empty() || points.size() % (2 * static_cast<std::size_t>(b)) != 0)
    throw Error("RayBatch: " + std::to_string(points.size()) + " point coordinates do not split into " +
                std::to_string(b) + " images of (u, v) pairs");
  RayBatch batch;
  batch.image = Tensor::from_host(ctx, {b, 3, image_size, image_size}, image);
  batch.points_host = points;
  batch.points = Tensor::from_host(ctx, {static_cast<std::int64_t>(points.size() / 2), 2}, points);
  batch.scale = Tensor::from_host(ctx, {b}, scales);
  return batch;
}

RayONet::RayONet(Context& ctx, const ModelConfig& config, Gradients gradients)
    : ctx_(ctx), weights_(ctx, config, gradients) {}

void RayONet::set_batchnorm_sync(BatchNormSync* sync) {
  for (auto& [name, bn] : weights_.batchnorms()) bn.sync = sync;
}

double RayONet::lap() {
  if (!timing_) return 0;
  ctx_.finish();
  const auto now = std::chrono::steady_clock::now();
  const double s = std::chrono::duration<double>(now - lap_start_).count();
  lap_start_ = now;
  return s;
}

Tensor RayONet::forward(const RayBatch& batch, BatchNormMode mode) {
  const std::int64_t b = batch.images(), t = batch.rays_per_image();
  if (b == 0 || t == 0 || batch.points.dim(0) != b * t || batch.scale.numel() != b)
    throw Error("RayONet::forward: batch of " + shape_string(batch.image.shape()) + " images, " +
                shape_string(batch.points.shape()) + " points and " + shape_string(batch.scale.shape()) +
                " scales is inconsistent");
  const ModelConfig& c = config();
  if (z_.shape() != Shape{b, c.global_dim}) z_ = Tensor::empty(ctx_, {b, c.global_dim});
  lap();
  Tensor no_map;  // C is computed at the rays only (encoder_local_at_rays)
  encoder_forward(ctx_, weights_, batch.image, mode, z_, no_map, encoder_cache_);

  // C_p: the local map at each ray (border padding, align_corners), L2-normalised.
  sampled_ = Tensor::empty(ctx_, {b * t, c.local_dim});
  encoder_local_at_rays(ctx_, weights_, batch.points_host, encoder_cache_, sampled_);
  c_p_ = Tensor::empty(ctx_, {b * t, c.local_dim});
  l2_normalize_forward(ctx_, sampled_, c_p_);
  const double encoder_s = lap();
  if (mode == BatchNormMode::Train) times_.encoder_forward += encoder_s;

  decoder_in_ = DecoderInputs{batch.points, c_p_, z_, batch.scale};
  Tensor logits = Tensor::empty(ctx_, {b * t, c.samples});
  decoder_forward(ctx_, weights_, decoder_in_, mode, logits, decoder_cache_);
  const double decoder_s = lap();
  if (mode == BatchNormMode::Train) times_.decoder_forward += decoder_s;
  trained_forward_ = mode == BatchNormMode::Train;
  batch_ = &batch;
  return logits;
}

void RayONet::backward(const Tensor& dlogits) {
  if (!trained_forward_ || !batch_) throw Error("RayONet::backward needs a Train-mode forward first");
  lap();
  Tensor dc_p = Tensor::empty(ctx_, c_p_.shape());
  Tensor dz = Tensor::empty(ctx_, z_.shape());
  decoder_backward(ctx_, weights_, decoder_in_, decoder_cache_, dlogits, dc_p, dz);
  times_.decoder_backward += lap();

  Tensor dsampled = Tensor::empty(ctx_, sampled_.shape());
  l2_normalize_backward(ctx_, sampled_, dc_p, dsampled);
  encoder_backward_at_rays(ctx_, weights_, encoder_cache_, dz, dsampled);
  times_.encoder_backward += lap();
}

}  // namespace rayonet

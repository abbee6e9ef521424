// The whole network G(p, C_p, z, s) = D(J(p, C_p), z, s): encoder, sampling of the local map
// at the rays, mixer and decoder, forward and backward (SPEC.md section 1).
#pragma once

#include <chrono>
#include <vector>

#include "core/model/decoder.hpp"
#include "core/model/encoder.hpp"
#include "core/model/weights.hpp"
#include "core/ops/sample.hpp"

namespace rayonet {

// One batch: B images and T rays per image.
struct RayBatch {
  Tensor image;                    // [B, 3, S, S], values in [0, 1]
  std::vector<float> points_host;  // [B, T, 2] p = (u, v) in [0, 1]^2; the host copy builds the sampling index
  Tensor points;                   // [B * T, 2], the same values on the device
  Tensor scale;                    // [B], s per image

  std::int64_t images() const { return image.empty() ? 0 : image.dim(0); }
  std::int64_t rays_per_image() const;

  // Uploads the host data: image [B, 3, S, S], points [B, T, 2], scales [B].
  static RayBatch from_host(Context& ctx, std::int64_t image_size, const std::vector<float>& image,
                            const std::vector<float>& points, const std::vector<float>& scales);
};

class RayONet {
 public:
  // Gradients::None for a model that only runs forward (reconstruction, evaluation).
  RayONet(Context& ctx, const ModelConfig& config, Gradients gradients = Gradients::Kept);

  ModelWeights& weights() { return weights_; }
  const ModelConfig& config() const { return weights_.config(); }

  // logits [B * T, M], rows image-major. Train mode uses batch statistics, updates the
  // running statistics and keeps what backward() needs (batch must stay alive until then);
  // Eval mode uses the running ones.
  Tensor forward(const RayBatch& batch, BatchNormMode mode);

  // From dlogits [B * T, M] of the last Train forward, overwrites every parameter gradient
  // in weights().grad(name).
  void backward(const Tensor& dlogits);

  // Train-mode batch norms (and CBNs) take their statistics over all processes through sync
  // (core/ops/batchnorm.hpp); null: over this process's batch, the default.
  void set_batchnorm_sync(BatchNormSync* sync);

  // Seconds spent in each part of Train-mode passes, summed since timing was switched on. With timing
  // on, the queue is drained between the parts (a little slower), so each time is its own.
  struct PartTimes {
    double encoder_forward = 0, decoder_forward = 0, decoder_backward = 0, encoder_backward = 0;
  };
  void set_timing(bool on) { timing_ = on, times_ = {}; }
  const PartTimes& part_times() const { return times_; }

  // Intermediates of the last forward, for tests and tools.
  const Tensor& global_feature() const { return z_; }     // z [B, D_global]
  const Tensor& sampled_local() const { return c_p_; }    // C_p [B * T, D_local], normalised

 private:
  Context& ctx_;
  ModelWeights weights_;
  const RayBatch* batch_ = nullptr;  // of the last Train forward
  bool trained_forward_ = false;
  EncoderCache encoder_cache_;
  DecoderCache decoder_cache_;
  DecoderInputs decoder_in_;
  Tensor z_, sampled_, c_p_;
  bool timing_ = false;
  PartTimes times_;
  std::chrono::steady_clock::time_point lap_start_;
  double lap();  // with timing on: drains the queue, returns seconds since the previous lap
};

}  // namespace rayonet

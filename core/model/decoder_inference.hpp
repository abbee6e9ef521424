// The mixer and decoder in eval mode for inference, fused: what decoder_forward computes in
// BatchNormMode::Eval, up to rounding, with a fraction of its passes over memory.
//   - Every weight matrix is packed once (gemm_pack_b), not again for each ray batch.
//   - Each CBN of one image is an affine map per column: gamma and beta come from the
//     image's condition c = (z, s), and eval mode normalises with the running statistics, so
//     relu(CBN(x)) = relu(a * x + b). set_condition computes a and b once per image.
//   - That CBN + ReLU is the second output of the GEMM that produces x (GemmEpilogue::out2),
//     fc_0's following CBN + ReLU folds into its own epilogue (scale a, bias a * bias + b),
//     and residual additions accumulate into x in place (beta = 1). A decoder block is then
//     two GEMM launches and nothing else.
//   - Each ReLU output is written with its NonzeroMask, and the next product skips the
//     8-ray blocks of its zero columns (skip_zeros; exact, the skipped terms are zeros).
// The layers come from the same table (weights.layers()), and the weight matrices and the
// mixer input from the training path's wrappers (core/model/layer_ops); only the fusions
// above differ. Training and validation keep decoder_forward: train mode needs the batch
// statistics.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/model/weights.hpp"
#include "core/ops/gemm.hpp"
#include "core/tensor.hpp"

namespace rayonet {

class DecoderInference {
 public:
  // Packs the weights; they must not change while this object is used.
  DecoderInference(Context& ctx, ModelWeights& weights);

  // On (the default), run() skips the zero blocks of the activations; off, it multiplies
  // every zero too (the dense products, for comparisons). Either gives the same bits.
  void set_skip_zeros(bool on) { skip_zeros_ = on; }

  // The image's condition: z [1, global_dim] (on the device) and its scale s.
  void set_condition(const Tensor& z, float scale);

  // Multiply-adds of the products, as dense products would do them and as done with the
  // zero blocks skipped (x 2, as FLOPs), summed over run() calls.
  struct SkipCounts {
    double dense_flops = 0, done_flops = 0;
  };
  // Counts into *counts from now on (null stops): each product then reads its mask back,
  // which waits for the device, so only for statistics.
  void count_skips(SkipCounts* counts) { counts_ = counts; }

  // What run() writes per ray and depth sample.
  enum class Output { Logits, Probabilities };

  // out [R, samples], logits or their sigmoid, for R rays of that image: points [R, 2] and
  // local [R, local_dim] (C_p, already L2-normalised), as DecoderInputs. Throws Error before
  // set_condition or on mismatched shapes.
  void run(const Tensor& points, const Tensor& local, Tensor& out, Output what = Output::Logits);
  // The same with C_p sampled from the image's channels-last local map [1, S/2, S/2,
  // local_dim] at the points (encoder_forward's `local`), the mixer's input rows written in
  // the same pass (sample_decoder_input): what reconstruction runs.
  void run_at_points(const Tensor& points, const Tensor& local_map, Tensor& out, Output what = Output::Logits);

 private:
  // One linear layer: the packed weight and its bias (null when it has none).
  struct Linear {
    PackedB weight;
    const Tensor* bias = nullptr;
  };
  // A per-column affine map followed by ReLU: relu(scale * x + shift).
  struct AffineRelu {
    Tensor scale, shift;
  };

  const Linear& layer(const std::string& name) const;
  // The activation that follows the residual stream after mixer block `mixer` or decoder
  // block `block` (one of them is -1): ReLU inside the mixer, else the next CBN + ReLU.
  const AffineRelu& next_activation(int mixer, int block) const;
  void ensure_scratch(std::int64_t rays);
  // run's checks of points and out, then the scratch for their R rays; returns R.
  std::int64_t check_run(const Tensor& points, const Tensor& out);
  // The first r rows of a scratch matrix, as [r, cols].
  static Tensor rows(const Tensor& scratch, std::int64_t r, std::int64_t cols);
  // The mixer and decoder from x0 = concat(p, C_p) and a0 = relu(x0), [R, mixer_in] each.
  void run_rows(const Tensor& x0, const Tensor& a0, Tensor& out, Output what);

  Context& ctx_;
  ModelWeights& weights_;
  std::map<std::string, Linear> layers_;
  std::map<std::string, std::vector<double>> host_;  // the tensors set_condition folds
  AffineRelu identity_relu_;                       // scale 1, shift 0
  std::map<std::string, AffineRelu> cbn_;          // by CBN name, for the current image
  std::map<std::string, Tensor> fc0_scale_, fc0_bias_;  // decoder fc_0 folded with its bn_1
  Tensor folded_;  // the per-column vectors above, one row each, written once per image
  bool skip_zeros_ = true;
  SkipCounts* counts_ = nullptr;
  bool have_condition_ = false;
  std::int64_t scratch_rays_ = 0;
  Tensor x0_, x_, a_, t_;
};

}  // namespace rayonet

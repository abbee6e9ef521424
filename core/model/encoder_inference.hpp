// The encoder in eval mode for inference, fused: what encoder_forward computes in
// BatchNormMode::Eval (z and the channels-last local map C), up to rounding, with a fraction
// of its passes over memory.
//   - An eval-mode BatchNorm2d is a per-channel affine map of its conv's output, so it folds
//     into the conv once: W'[c] = a[c] W[c] and bias b'[c] = beta[c] - mean[c] a[c], with
//     a = gamma / sqrt(running_var + eps), in double.
//   - The folded conv adds its bias, the block's shortcut and the ReLU as it stores its
//     output (Conv2dEpilogue): a BasicBlock is its two convolutions (three with a
//     downsample, whose output the second one accumulates onto, its bias carrying both).
//   - A folded 3x3 conv that runs by Winograd on this device keeps its transformed kernels
//     (conv2d_winograd.hpp), computed once here, not once per image.
// The layers come from the same table (weights.layers()), the ImageNet normalisation, the
// global feature and the local map from encoder_forward's own functions (core/model/encoder);
// only the folding and the fused epilogues differ. Training keeps encoder_forward: train mode
// needs the batch statistics and the intermediate maps.
#pragma once

#include <array>
#include <map>
#include <string>

#include "core/model/weights.hpp"
#include "core/ops/conv2d.hpp"
#include "core/ops/conv2d_winograd.hpp"
#include "core/tensor.hpp"

namespace rayonet {

class EncoderInference {
 public:
  // Folds every batch norm into its conv; the weights must not change while this object is used.
  EncoderInference(Context& ctx, ModelWeights& weights);

  // image [B, 3, S, S] in [0, 1]; z [B, global_dim] and local [B, S/2, S/2, local_dim], as
  // encoder_forward in eval mode. Throws Error on mismatched shapes before anything is
  // enqueued.
  void run(const Tensor& image, Tensor& z, Tensor& local);

 private:
  // A conv with its batch norm folded in, and its Winograd transforms for 2x2 and 4x4 tiles,
  // each made at the first run that takes it (empty until then).
  struct FoldedConv {
    Tensor weight, bias;
    Conv2dParams params;
    mutable std::array<WinogradWeights, 2> winograd;
  };

  const FoldedConv& conv(const std::string& name) const;  // by the conv's layer name
  // y = the folded conv of x with `bias` (null: none) and the epilogue.
  void run_conv(const FoldedConv& f, const Tensor& x, const Tensor* bias, Tensor& y, const Conv2dEpilogue& epilogue);
  Tensor run_conv(const FoldedConv& f, const Tensor& x, const Tensor* bias, const Conv2dEpilogue& epilogue);

  Context& ctx_;
  const ModelWeights& weights_;
  std::map<std::string, FoldedConv> convs_;
  // Per block with a downsample: its folded bias plus conv2's, the whole block's bias (the
  // second conv adds onto the downsample's output).
  std::map<std::string, Tensor> shortcut_bias_;
};

}  // namespace rayonet

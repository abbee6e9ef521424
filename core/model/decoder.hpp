// The local context mixer J and the occupancy decoder D of Ray-ONet (SPEC section 1):
//   logits = D(J(concat(p, C_p)), concat(z, s)),
// forward in train or eval mode and backward, on the parameters "decoder.*" of ModelWeights.
// J is mixer_blocks ResnetBlockFC (decoder.fc_geo1..), D is decoder_blocks CResnetBlockConv1d
// (decoder.block0..) and a head CBN -> ReLU -> decoder.fc_out. Rays are rows; the T rays of
// each of B images are consecutive (row = b * T + t), and CBN takes its batch statistics over
// all B * T rays.
#pragma once

#include <vector>

#include "core/model/weights.hpp"
#include "core/ops/batchnorm.hpp"
#include "core/ops/gemm.hpp"
#include "core/tensor.hpp"

namespace rayonet {

// Inputs for B images x T rays.
struct DecoderInputs {
  Tensor points;  // [B * T, 2]  p = (u, v)
  Tensor local;   // [B * T, local_dim]  C_p, already L2-normalised
  Tensor z;       // [B, global_dim]
  Tensor scale;   // [B]  s
};

// One conditional batch norm: its per-image scale and shift and the statistics it used.
struct CbnCache {
  Tensor gamma, beta;  // [B, hidden]
  BatchNormSaved saved;
};

// What backward needs, and no more: the CBN and ReLU outputs are recomputed from their inputs
// (cbn_apply, relu_forward), and the mixer's first input from DecoderInputs.
struct DecoderCache {
  std::int64_t images = 0, rays = 0;  // B and B * T of the forward pass
  Tensor condition;                   // c = concat(z, s) [B, condition_dim]
  struct MixerBlock {
    Tensor x;   // block input [R, in]; empty for the first block (it is concat(p, C_p))
    Tensor a1;  // relu(fc_0(relu(x))) [R, hidden]
    NonzeroMask a1_mask;
  };
  struct DecoderBlock {
    Tensor x, h;  // block input and fc_0's output, [R, hidden]
    CbnCache bn_0, bn_1;
  };
  std::vector<MixerBlock> mixer;
  std::vector<DecoderBlock> blocks;
  Tensor head_x;  // input of the head CBN [R, hidden]
  CbnCache head_bn;
};

// logits must be [B * T, samples]. Train mode normalises with batch statistics and updates
// the running statistics in weights (weights.batchnorm("decoder.block0.bn_0.bn"), ...); Eval
// uses them. Fills cache for decoder_backward. Throws Error on mismatched shapes before
// anything is enqueued.
void decoder_forward(Context& ctx, ModelWeights& weights, const DecoderInputs& in, BatchNormMode mode, Tensor& logits,
                     DecoderCache& cache);

// From dlogits [B * T, samples]: writes (overwrites) the gradient of every decoder.* parameter
// into weights.grad(name), and dlocal [B * T, local_dim] and dz [B, global_dim]. in and cache
// must be those of the forward pass (the weights unchanged since). p and s get no gradient.
void decoder_backward(Context& ctx, ModelWeights& weights, const DecoderInputs& in, const DecoderCache& cache,
                      const Tensor& dlogits, Tensor& dlocal, Tensor& dz);

}  // namespace rayonet

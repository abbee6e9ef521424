// Batch normalisation, forward and backward, PyTorch semantics (BatchNorm1d / BatchNorm2d):
// train mode normalises with the batch statistics (biased variance) and updates the running
// statistics with the unbiased variance; eval mode normalises with the running statistics.
// All reductions are deterministic (core/ops/reduce.hpp).
//
// BatchNorm2d works on NCHW images, per channel over (N, H, W); BatchNorm1d on row-major
// [R, C] ray batches, per column over the rows (PyTorch's BatchNorm1d on [B, C, T] with the
// B * T rays as rows). Gradients are written, not accumulated.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/ops/reduce.hpp"
#include "core/tensor.hpp"

namespace rayonet {

enum class BatchNormMode { Train, Eval };

class BatchNormSync;  // below

// The running statistics of one layer, as PyTorch keeps them.
struct BatchNormState {
  Tensor running_mean, running_var;  // [C]
  std::int64_t num_batches_tracked = 0;
  float momentum = 0.1f;
  float eps = 1e-5f;
  // Train-mode statistics over all processes through this (null: this process's batch), as
  // PyTorch's SyncBatchNorm holds its process group; the model sets it (RayONet).
  BatchNormSync* sync = nullptr;

  // Running mean 0 and running variance 1, as a new PyTorch layer starts.
  static BatchNormState create(Context& ctx, std::int64_t channels);
};

// What forward leaves for backward.
struct BatchNormSaved {
  Tensor mean, inv_std;  // [C]: the statistics x was normalised with, inv_std = 1 / sqrt(var + eps)
  BatchNormMode mode = BatchNormMode::Eval;
  std::int64_t count = 0;  // values per channel
  // Train mode under a BatchNormSync: the values per channel over all processes (the
  // statistics are theirs, and backward sums its statistics path over them too); 0 otherwise.
  std::int64_t global_count = 0;
  BatchNormSync* sync = nullptr;  // the one the statistics went through, for backward
};

// Synchronised batch statistics for data-parallel training (core/train/distributed.hpp):
// for a layer that holds one (BatchNormState::sync), train-mode statistics are taken over the
// batches of all processes (per-channel count, sum and sum of squares summed across them, in
// double), and backward
// sums sum(dy) and sum(dy * (x - mean)) across them for the batch-statistics path of dx;
// dgamma and dbeta stay this process's share (the trainer averages gradients). Without one
// (the default) every op here is exactly what it was without it.
class BatchNormSync {
 public:
  virtual ~BatchNormSync() = default;
  virtual void allreduce_sum(double* values, std::size_t n) = 0;  // in place, over processes
};

// The statistics step alone (CBN uses it): train mode reduces x (count must exceed 1),
// updates the running statistics and counts the batch; eval mode takes the running
// statistics. Fills saved (allocating its tensors).
void batchnorm_statistics(Context& ctx, const Tensor& x, const ChannelLayout& layout, BatchNormState& state,
                          BatchNormMode mode, BatchNormSaved& saved);

// What batchnorm_forward adds to the normalised values, in this order: a residual of x's
// shape, then a ReLU (a ResNet block's shortcut and activation).
struct BatchNormEpilogue {
  const Tensor* residual = nullptr;
  bool relu = false;
};

// out = (x - mean) * inv_std [* gamma + beta], then the epilogue. gamma and beta are [C], both
// given (affine) or both null. out has x's shape.
void batchnorm_forward(Context& ctx, const Tensor& x, const ChannelLayout& layout, const Tensor* gamma,
                       const Tensor* beta, BatchNormState& state, BatchNormMode mode, Tensor& out,
                       BatchNormSaved& saved, const BatchNormEpilogue& epilogue = {});

// dx from dout; dgamma = sum(dout * xhat) and dbeta = sum(dout) when affine (both given
// exactly when gamma is). In train mode dx includes the path through the batch statistics.
void batchnorm_backward(Context& ctx, const Tensor& dout, const Tensor& x, const ChannelLayout& layout,
                        const Tensor* gamma, const BatchNormSaved& saved, Tensor& dx, Tensor* dgamma, Tensor* dbeta);

// x is [N, C, H, W].
inline void batchnorm2d_forward(Context& ctx, const Tensor& x, const Tensor* gamma, const Tensor* beta,
                                BatchNormState& state, BatchNormMode mode, Tensor& out, BatchNormSaved& saved,
                                const BatchNormEpilogue& epilogue = {}) {
  batchnorm_forward(ctx, x, nchw_layout(x), gamma, beta, state, mode, out, saved, epilogue);
}
inline void batchnorm2d_backward(Context& ctx, const Tensor& dout, const Tensor& x, const Tensor* gamma,
                                 const BatchNormSaved& saved, Tensor& dx, Tensor* dgamma, Tensor* dbeta) {
  batchnorm_backward(ctx, dout, x, nchw_layout(x), gamma, saved, dx, dgamma, dbeta);
}

}  // namespace rayonet

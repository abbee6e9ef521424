// Conditional batch norm (CBN) of the occupancy decoder, optionally fused with the ReLU that
// follows it:
//   out[b, t, c] = act(gamma[b, c] * BatchNorm1d(x, affine=False)[b, t, c] + beta[b, c]).
// x is [B * T, C] row-major: T rays of each of B images; gamma and beta are [B, C], one row
// per image (from the condition vector). The batch statistics are taken over all B * T rays
// (train mode); eval mode uses the running statistics. Gradients are written, not accumulated
// (but for cbn_backward's add_to_dx).
#pragma once

#include "core/ops/batchnorm.hpp"
#include "core/ops/gemm.hpp"
#include "core/tensor.hpp"

namespace rayonet {

// relu: out = max(cbn(x), 0). Fills saved for cbn_backward, and in train mode updates state
// (B * T must exceed 1).
void cbn_forward(Context& ctx, const Tensor& x, const Tensor& gamma, const Tensor& beta, BatchNormState& state,
                 BatchNormMode mode, bool relu, Tensor& out, BatchNormSaved& saved);

// cbn_forward's output from statistics it already took (saved), bitwise the same values: lets
// a layer recompute its normalised activations in backward instead of keeping them. With
// MatrixLayout::GemmPanels (C a multiple of the panels' width) out holds them as a product's
// op(B) panels, for a weight gradient that reads them without packing them.
void cbn_apply(Context& ctx, const Tensor& x, const Tensor& gamma, const Tensor& beta, const BatchNormSaved& saved,
               bool relu, Tensor& out, MatrixLayout layout = MatrixLayout::RowMajor);

// dx ([B * T, C]), dgamma[b, c] = sum_t g * xhat and dbeta[b, c] = sum_t g ([B, C]), where g is
// dout through the ReLU when relu (the mask is recomputed from x, gamma and beta, so they must
// be the tensors forward saw). In train mode dx includes the path through the batch statistics.
// add_to_dx: dx += the gradient (a residual stream's), in the one pass that writes it.
void cbn_backward(Context& ctx, const Tensor& dout, const Tensor& x, const Tensor& gamma, const Tensor& beta,
                  const BatchNormSaved& saved, bool relu, Tensor& dx, Tensor& dgamma, Tensor& dbeta,
                  bool add_to_dx = false);

}  // namespace rayonet

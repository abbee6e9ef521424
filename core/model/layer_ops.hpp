// The ops on layers of core/model/layers that several forms of the network run: the encoder's
// linear layers, the training decoder (decoder.cpp) and the inference decoder
// (decoder_inference.cpp, which packs the same weight matrices and builds the same mixer
// input, and fuses the rest into its products' epilogues).
#pragma once

#include "core/model/layers.hpp"
#include "core/model/weights.hpp"
#include "core/ops/gemm.hpp"
#include "core/tensor.hpp"

namespace rayonet {

// A linear layer's weight ([out, in], or a kernel-1 Conv1d's [out, in, 1]) as the [out, in] matrix.
Tensor weight_matrix(const ModelWeights& w, const LinearLayer& layer);

// A 1x1 Conv2d as the linear layer it is on rows of its input's channels (its weight
// [out, in, 1, 1] viewed as [out, in]).
LinearLayer as_linear(const Conv2dLayer& conv);

// y = x W^T [+ b] [+ beta * y], then ReLU when relu: nn.Linear and kernel-1 Conv1d on rows.
// x_mask (x's NonzeroMask) lets the product skip x's zero blocks; y_mask receives y's.
void linear_forward(Context& ctx, const ModelWeights& w, const LinearLayer& layer, const Tensor& x, float beta,
                    bool relu, Tensor& y, const NonzeroMask* x_mask = nullptr, NonzeroMask* y_mask = nullptr);

// Backward of linear_forward without its ReLU: writes dW = dy^T x and db = the column sums of
// dy into the gradients, then dx = dy W + dx_beta * dx. dx is written last, so it may share
// x's buffer (the in-order queue runs the dW product first). dy_mask: a NonzeroMask that
// covers dy's nonzeros (the forward ReLU output's, for the gradient behind that ReLU).
// x_layout: x's [R, in] values row-major, or as the dW product's op(B) panels (a multiple of
// their width wide), which it then reads as they are.
void linear_backward(Context& ctx, const ModelWeights& w, const LinearLayer& layer, const Tensor& x, const Tensor& dy,
                     float dx_beta, Tensor& dx, const NonzeroMask* dy_mask = nullptr,
                     MatrixLayout x_layout = MatrixLayout::RowMajor);

// The mixer's input x = concat(p, C_p) [R, mixer_in] from points [R, 2] and local [R, local_dim].
void mixer_input(Context& ctx, const Tensor& points, const Tensor& local, Tensor& x);

}  // namespace rayonet

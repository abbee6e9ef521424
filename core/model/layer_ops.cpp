#include "core/model/layer_ops.hpp"

#include "core/ops/concat.hpp"
#include "core/ops/reduce.hpp"

namespace rayonet {

namespace {

// Column sums of dy [rows, C] (bias gradients) in channel_sums' fixed order; its second
// output, the sums of squares, is not needed.
void column_sums(Context& ctx, const Tensor& dy, Tensor& sums) {
  const std::int64_t C = dy.dim(1);
  Tensor zero = Tensor::zeros(ctx, {C}), unused = Tensor::empty(ctx, {C});
  channel_sums(ctx, dy, dy, zero, rows_layout(dy), sums, unused);
}

Tensor matrix(const Tensor& t) { return t.view({t.dim(0), t.numel() / t.dim(0)}); }

}  // namespace

Tensor weight_matrix(const ModelWeights& w, const LinearLayer& layer) {
  return matrix(w.tensor(layer.name + ".weight"));
}

LinearLayer as_linear(const Conv2dLayer& conv) {
  if (conv.kernel != 1) throw Error("as_linear: " + conv.name + " is a " + std::to_string(conv.kernel) + "x" +
                                    std::to_string(conv.kernel) + " convolution, not 1x1");
  LinearLayer l;
  l.name = conv.name;
  l.in = conv.in;
  l.out = conv.out;
  l.bias = conv.bias;
  return l;
}

void linear_forward(Context& ctx, const ModelWeights& w, const LinearLayer& layer, const Tensor& x, float beta,
                    bool relu, Tensor& y, const NonzeroMask* x_mask, NonzeroMask* y_mask) {
  GemmEpilogue e;
  e.bias = layer.bias ? &w.tensor(layer.name + ".bias") : nullptr;
  e.relu = relu;
  e.mask = y_mask;
  gemm(ctx, Transpose::No, Transpose::Yes, 1.0f, x, weight_matrix(w, layer), beta, y, e, x_mask);
}

void linear_backward(Context& ctx, const ModelWeights& w, const LinearLayer& layer, const Tensor& x, const Tensor& dy,
                     float dx_beta, Tensor& dx, const NonzeroMask* dy_mask, MatrixLayout x_layout) {
  Tensor dweight = matrix(w.grad(layer.name + ".weight"));
  if (x_layout == MatrixLayout::GemmPanels) {
    if (x.shape() != Shape{dy.dim(0), dweight.dim(1)} || dweight.dim(1) % gemm_panel_layout(1, dweight.dim(1)).width)
      throw Error("linear_backward: x in panels must be [" + std::to_string(dy.dim(0)) + ", " +
                  std::to_string(dweight.dim(1)) + "] in whole panels, got " + shape_string(x.shape()));
    GemmShape s;  // dW [out, in] = dy^T [out, R] x [R, in]
    s.trans_a = Transpose::Yes;
    s.m = dweight.dim(0);
    s.n = dweight.dim(1);
    s.k = dy.dim(0);
    gemm_strided_batched_panels(ctx, s, {&dy.buffer(), 0, dy.dim(1)}, 0, x.buffer(), 0, 0,
                                {&dweight.buffer(), 0, dweight.dim(1)}, 0, 1);
  } else {
    gemm(ctx, Transpose::Yes, Transpose::No, 1.0f, dy, x, 0.0f, dweight);
  }
  if (layer.bias) {
    Tensor dbias = w.grad(layer.name + ".bias");
    column_sums(ctx, dy, dbias);
  }
  gemm(ctx, Transpose::No, Transpose::No, 1.0f, dy, weight_matrix(w, layer), dx_beta, dx, {}, dy_mask);
}

void mixer_input(Context& ctx, const Tensor& points, const Tensor& local, Tensor& x) {
  concat_columns_forward(ctx, {points, local}, x);
}

}  // namespace rayonet

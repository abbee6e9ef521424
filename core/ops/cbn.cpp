#include "core/ops/cbn.hpp"

#include <string>
#include <vector>

#include "core/ops/cbn_args.hpp"
#include "core/ops/kernel_args.hpp"
#include "core/ops/nchw_checks.hpp"
#include "core/ops/norm_params.hpp"
#include "core/ops/reduce.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

constexpr std::int64_t kRowsPerBlock = 256;  // rays per work-item in the first pass of dgamma, dbeta

std::size_t ceil_div(std::int64_t a, std::int64_t b) { return static_cast<std::size_t>((a + b - 1) / b); }

// Checks x ([B * T, C]) against gamma and beta ([B, C]) and returns T.
std::int64_t rays_per_image(const char* op, const Tensor& x, const Tensor& gamma, const Tensor& beta) {
  if (x.rank() != 2 || x.empty())
    throw Error(std::string(op) + ": x must be a non-empty [B * T, C], got " + shape_string(x.shape()));
  if (gamma.rank() != 2 || gamma.empty())
    throw Error(std::string(op) + ": gamma must be a non-empty [B, C], got " + shape_string(gamma.shape()));
  const std::int64_t B = gamma.dim(0), C = x.dim(1);
  detail::check_shape(op, "gamma", gamma.shape(), {B, C});
  detail::check_shape(op, "beta", beta.shape(), {B, C});
  if (x.dim(0) % B != 0)
    throw Error(std::string(op) + ": " + std::to_string(x.dim(0)) + " rays do not split into " + std::to_string(B) +
                " images");
  return x.dim(0) / B;
}

// The arguments cbn_forward and cbn_backward_dx share: x, the saved statistics, gamma, beta.
CbnRowsArgs rows_args(const Tensor& x, const Tensor& gamma, const Tensor& beta, const BatchNormSaved& saved,
                      std::int64_t rays, bool relu) {
  CbnRowsArgs a;
  a.rows = x.dim(0);
  a.channels = x.dim(1);
  a.rays_per_image = rays;
  a.relu = relu;
  a.in = normalized_operands(x, saved, &gamma, &beta);
  return a;
}

}  // namespace

void cbn_forward(Context& ctx, const Tensor& x, const Tensor& gamma, const Tensor& beta, BatchNormState& state,
                 BatchNormMode mode, bool relu, Tensor& out, BatchNormSaved& saved) {
  const char* op = "cbn_forward";
  rays_per_image(op, x, gamma, beta);
  detail::check_shape(op, "out", out.shape(), x.shape());
  batchnorm_statistics(ctx, x, rows_layout(x), state, mode, saved);
  cbn_apply(ctx, x, gamma, beta, saved, relu, out);
}

void cbn_apply(Context& ctx, const Tensor& x, const Tensor& gamma, const Tensor& beta, const BatchNormSaved& saved,
               bool relu, Tensor& out, MatrixLayout layout) {
  const NormParams np = norm_params(ctx);
  const char* op = "cbn_apply";
  const std::int64_t T = rays_per_image(op, x, gamma, beta);
  const std::int64_t R = x.dim(0), C = x.dim(1);
  detail::check_shape(op, "out", out.shape(), x.shape());
  detail::check_shape(op, "saved mean", saved.mean.shape(), {C});
  detail::check_shape(op, "saved inv_std", saved.inv_std.shape(), {C});
  CbnRowsArgs args = rows_args(x, gamma, beta, saved, T, relu);
  if (layout == MatrixLayout::GemmPanels) {
    args.panel_width = gemm_panel_layout(R, C).width;
    if (C % args.panel_width != 0 || args.panel_width % np.vec != 0)
      throw Error(std::string(op) + ": GEMM panels need channels in whole panels of " +
                  std::to_string(args.panel_width) + ", got " + std::to_string(C));
  }
  args.out = operand(out);
  launch(ctx, ctx.kernel("cbn.cl", "cbn_forward", np.options), {ceil_div(C, np.vec), ceil_div(R, np.rows_per_item)},
         {np.tile, np.tile}, args.forward_list());
}

void cbn_backward(Context& ctx, const Tensor& dout, const Tensor& x, const Tensor& gamma, const Tensor& beta,
                  const BatchNormSaved& saved, bool relu, Tensor& dx, Tensor& dgamma, Tensor& dbeta,
                  bool add_to_dx) {
  const NormParams np = norm_params(ctx);
  const char* op = "cbn_backward";
  const std::int64_t T = rays_per_image(op, x, gamma, beta);
  const std::int64_t R = x.dim(0), C = x.dim(1), B = gamma.dim(0);
  detail::check_shape(op, "dout", dout.shape(), x.shape());
  detail::check_shape(op, "dx", dx.shape(), x.shape());
  detail::check_shape(op, "dgamma", dgamma.shape(), {B, C});
  detail::check_shape(op, "dbeta", dbeta.shape(), {B, C});
  detail::check_shape(op, "saved mean", saved.mean.shape(), {C});
  detail::check_shape(op, "saved inv_std", saved.inv_std.shape(), {C});
  if (saved.count != R)
    throw Error("cbn_backward: saved statistics are of " + std::to_string(saved.count) + " rays, x has " +
                std::to_string(R));

  // dbeta and sum_t g * (x - mean) per (image, channel), which cbn_backward_params scales into dgamma.
  const std::int64_t parts = static_cast<std::int64_t>(ceil_div(T, kRowsPerBlock));
  Buffer<float> part = ctx.alloc<float>(static_cast<std::size_t>(2 * parts * B * C));
  CbnBackwardPartialArgs partial_args;
  partial_args.images = B;
  partial_args.channels = C;
  partial_args.rays_per_image = T;
  partial_args.rows_per_block = kRowsPerBlock;
  partial_args.parts = parts;
  partial_args.relu = relu;
  partial_args.dout = operand(dout);
  partial_args.in = normalized_operands(x, saved, &gamma, &beta);
  partial_args.partials = operand(part);
  launch(ctx, ctx.kernel("cbn.cl", "cbn_backward_partial", np.options),
         {ceil_div(C, np.vec), static_cast<std::size_t>(parts), static_cast<std::size_t>(B)}, {np.tile, 1, np.tile},
         partial_args.list());
  Tensor dbeta_flat = dbeta.view({B * C}), dgamma_flat = dgamma.view({B * C});
  merge_sums(ctx, part, parts, B * C, dbeta_flat, dgamma_flat);

  Buffer<float> coef = ctx.alloc<float>(static_cast<std::size_t>(2 * C));
  // Under a BatchNormSync (see batchnorm.hpp) the kernel leaves the sums over this process's
  // rays (inv_count 1); they are summed over processes and scaled by the count over all here.
  const bool synced = saved.mode == BatchNormMode::Train && saved.global_count > 0;
  CbnBackwardParamsArgs params_args;
  params_args.images = B;
  params_args.channels = C;
  params_args.train = saved.mode == BatchNormMode::Train;
  params_args.inv_count = synced ? 1.0f : static_cast<float>(1.0 / static_cast<double>(R));
  params_args.inv_std = operand(saved.inv_std);
  params_args.gamma = operand(gamma);
  params_args.dgamma = operand(dgamma);
  params_args.dbeta = operand(dbeta);
  params_args.coef = operand(coef);
  launch(ctx, ctx.kernel("cbn.cl", "cbn_backward_params", np.options), {static_cast<std::size_t>(C)}, {np.local},
         params_args.list());
  if (synced) {
    BatchNormSync* sync = saved.sync;
    if (!sync) throw Error("cbn_backward: saved statistics of all processes without their BatchNormSync");
    std::vector<float> k = ctx.download(coef);
    std::vector<double> sums(k.begin(), k.end());
    sync->allreduce_sum(sums.data(), sums.size());
    const float inv_count = static_cast<float>(1.0 / static_cast<double>(saved.global_count));
    for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<float>(sums[i]) * inv_count;
    ctx.write(coef, k.data());
  }
  CbnRowsArgs dx_args = rows_args(x, gamma, beta, saved, T, relu);
  dx_args.dout = operand(dout);
  dx_args.coef = operand(coef);
  dx_args.add_to_dx = add_to_dx;
  dx_args.out = operand(dx);
  launch(ctx, ctx.kernel("cbn.cl", "cbn_backward_dx", np.options), {ceil_div(C, np.vec), ceil_div(R, np.rows_per_item)},
         {np.tile, np.tile}, dx_args.backward_dx_list());
}

}  // namespace rayonet

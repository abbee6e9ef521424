#include "core/ops/batchnorm.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/ops/batchnorm_args.hpp"
#include "core/ops/kernel_args.hpp"
#include "core/ops/norm_params.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

std::size_t ceil_div(std::int64_t a, std::int64_t b) { return static_cast<std::size_t>((a + b - 1) / b); }

void check_vector(const char* op, const char* name, const Tensor& t, std::int64_t n) {
  if (t.rank() != 1 || t.dim(0) != n)
    throw Error(std::string(op) + ": " + name + " must be [" + std::to_string(n) + "], got " + shape_string(t.shape()));
}

void check_same_shape(const char* op, const char* name, const Tensor& t, const Tensor& x) {
  if (t.shape() != x.shape())
    throw Error(std::string(op) + ": " + name + " " + shape_string(t.shape()) + " does not match x " +
                shape_string(x.shape()));
}

void check_input(const char* op, const Tensor& x, const ChannelLayout& l) {
  if (l.outer <= 0 || l.channels <= 0 || l.inner <= 0 || x.empty())
    throw Error(std::string(op) + ": empty input " + shape_string(x.shape()));
  if (x.numel() != l.numel())
    throw Error(std::string(op) + ": x " + shape_string(x.shape()) + " does not match its layout [" +
                std::to_string(l.outer) + ", " + std::to_string(l.channels) + ", " + std::to_string(l.inner) + "]");
}

// The data as the elementwise kernels see it (kernels/batchnorm.cl): rows of width floats.
struct Rows {
  std::int64_t width, rows;
  int planes;
};
Rows rows_of(const ChannelLayout& l) {
  if (l.inner == 1) return {l.channels, l.outer, 0};
  return {l.inner, l.outer * l.channels, 1};
}

// The elementwise kernels' work-items: per vector of channels and run of rows, or per run of
// vectors and plane.
std::size_t elementwise_items0(const Rows& r, const NormParams& np) {
  return r.planes ? ceil_div(r.width, np.vec * np.rows_per_item * static_cast<std::int64_t>(np.tile)) * np.tile
                  : ceil_div(r.width, np.vec);
}
std::size_t elementwise_items1(const Rows& r, const NormParams& np) {
  return r.planes ? static_cast<std::size_t>(r.rows) : ceil_div(r.rows, np.rows_per_item);
}

// Replaces this process's batch mean and biased variance (on the device) by those of all
// processes; returns the values per channel over all of them.
std::int64_t synchronise_moments(Context& ctx, BatchNormSync& sync, Tensor& mean, Tensor& var, std::int64_t count) {
  const std::size_t C = static_cast<std::size_t>(mean.numel());
  const std::vector<float> m = mean.to_host(ctx), v = var.to_host(ctx);
  std::vector<double> sums(2 * C + 1);
  const double n = static_cast<double>(count);
  for (std::size_t c = 0; c < C; ++c) {
    const double mc = m[c];
    sums[c] = n * mc;                                     // sum of x
    sums[C + c] = n * (static_cast<double>(v[c]) + mc * mc);  // sum of x^2
  }
  sums[2 * C] = n;
  sync.allreduce_sum(sums.data(), sums.size());
  const double total = sums[2 * C];
  std::vector<float> gm(C), gv(C);
  for (std::size_t c = 0; c < C; ++c) {
    const double mc = sums[c] / total;
    gm[c] = static_cast<float>(mc);
    gv[c] = static_cast<float>(std::max(0.0, sums[C + c] / total - mc * mc));
  }
  ctx.write(mean.buffer(), gm.data());
  ctx.write(var.buffer(), gv.data());
  return static_cast<std::int64_t>(std::llround(total));
}

}  // namespace

BatchNormState BatchNormState::create(Context& ctx, std::int64_t channels) {
  if (channels <= 0) throw Error("BatchNormState::create: channels must be positive, got " + std::to_string(channels));
  BatchNormState s;
  s.running_mean = Tensor::zeros(ctx, {channels});
  s.running_var = Tensor::empty(ctx, {channels});
  ctx.fill(s.running_var.buffer(), 1.0f);
  return s;
}

void batchnorm_statistics(Context& ctx, const Tensor& x, const ChannelLayout& l, BatchNormState& state,
                          BatchNormMode mode, BatchNormSaved& saved) {
  const NormParams np = norm_params(ctx);
  const char* op = "batchnorm";
  check_input(op, x, l);
  const std::int64_t C = l.channels;
  check_vector(op, "running_mean", state.running_mean, C);
  check_vector(op, "running_var", state.running_var, C);
  if (!(state.eps > 0.0f)) throw Error("batchnorm: eps must be positive, got " + std::to_string(state.eps));
  if (!(state.momentum >= 0.0f && state.momentum <= 1.0f))
    throw Error("batchnorm: momentum must be in [0, 1], got " + std::to_string(state.momentum));
  const bool train = mode == BatchNormMode::Train;
  if (train && l.count() < 2)
    throw Error("batchnorm: train mode needs more than 1 value per channel, got input " + shape_string(x.shape()));

  saved.mean = Tensor::empty(ctx, {C});
  saved.inv_std = Tensor::empty(ctx, {C});
  saved.mode = mode;
  saved.count = l.count();
  const std::size_t global = static_cast<std::size_t>(C);
  if (train) {
    Tensor var = Tensor::empty(ctx, {C});
    channel_moments(ctx, x, l, saved.mean, var);
    double n = static_cast<double>(l.count());
    saved.global_count = 0;
    saved.sync = state.sync;
    if (state.sync) {
      saved.global_count = synchronise_moments(ctx, *state.sync, saved.mean, var, l.count());
      n = static_cast<double>(saved.global_count);
    }
    BnStatsTrainArgs args;
    args.channels = C;
    args.momentum = state.momentum;
    args.eps = state.eps;
    args.unbias = static_cast<float>(n / (n - 1));
    args.mean = operand(saved.mean);
    args.var = operand(var);
    args.running_mean = operand(state.running_mean);
    args.running_var = operand(state.running_var);
    args.inv_std = operand(saved.inv_std);
    launch(ctx, ctx.kernel("batchnorm.cl", "bn_stats_train", np.options), {global}, {np.local}, args.list());
    ++state.num_batches_tracked;
  } else {
    BnStatsEvalArgs args;
    args.channels = C;
    args.eps = state.eps;
    args.running_mean = operand(state.running_mean);
    args.running_var = operand(state.running_var);
    args.mean = operand(saved.mean);
    args.inv_std = operand(saved.inv_std);
    launch(ctx, ctx.kernel("batchnorm.cl", "bn_stats_eval", np.options), {global}, {np.local}, args.list());
  }
}

void batchnorm_forward(Context& ctx, const Tensor& x, const ChannelLayout& l, const Tensor* gamma, const Tensor* beta,
                       BatchNormState& state, BatchNormMode mode, Tensor& out, BatchNormSaved& saved,
                       const BatchNormEpilogue& epilogue) {
  const NormParams np = norm_params(ctx);
  const char* op = "batchnorm_forward";
  check_input(op, x, l);
  check_same_shape(op, "out", out, x);
  if ((gamma == nullptr) != (beta == nullptr)) throw Error("batchnorm_forward: give both gamma and beta, or neither");
  if (gamma) {
    check_vector(op, "gamma", *gamma, l.channels);
    check_vector(op, "beta", *beta, l.channels);
  }
  if (epilogue.residual) check_same_shape(op, "residual", *epilogue.residual, x);
  batchnorm_statistics(ctx, x, l, state, mode, saved);

  const Rows r = rows_of(l);
  BnForwardArgs args;
  args.width = r.width;
  args.rows = r.rows;
  args.channels = l.channels;
  args.planes = r.planes;
  args.affine = gamma != nullptr;
  args.in = normalized_operands(x, saved, gamma, beta);
  args.residual = operand(epilogue.residual);
  args.relu = epilogue.relu;
  args.out = operand(out);
  launch(ctx, ctx.kernel("batchnorm.cl", "bn_forward", np.options), {elementwise_items0(r, np), elementwise_items1(r, np)},
         {np.tile, np.tile}, args.list());
}

void batchnorm_backward(Context& ctx, const Tensor& dout, const Tensor& x, const ChannelLayout& l, const Tensor* gamma,
                        const BatchNormSaved& saved, Tensor& dx, Tensor* dgamma, Tensor* dbeta) {
  const NormParams np = norm_params(ctx);
  const char* op = "batchnorm_backward";
  check_input(op, x, l);
  check_same_shape(op, "dout", dout, x);
  check_same_shape(op, "dx", dx, x);
  const std::int64_t C = l.channels;
  check_vector(op, "saved mean", saved.mean, C);
  check_vector(op, "saved inv_std", saved.inv_std, C);
  if (saved.count != l.count())
    throw Error("batchnorm_backward: saved statistics are of " + std::to_string(saved.count) +
                " values per channel, x has " + std::to_string(l.count()));
  if ((dgamma != nullptr) != (gamma != nullptr) || (dbeta != nullptr) != (gamma != nullptr))
    throw Error("batchnorm_backward: dgamma and dbeta are given exactly when gamma is");
  if (gamma) {
    check_vector(op, "gamma", *gamma, C);
    check_vector(op, "dgamma", *dgamma, C);
    check_vector(op, "dbeta", *dbeta, C);
  }

  // sum(dout) and sum(dout * (x - mean)) feed dgamma, dbeta and the batch-statistics path of dx.
  Tensor sum_dy = Tensor::empty(ctx, {C}), sum_dyxmu = Tensor::empty(ctx, {C});
  channel_sums(ctx, dout, x, saved.mean, l, sum_dy, sum_dyxmu);
  Buffer<float> coef = ctx.alloc<float>(static_cast<std::size_t>(3 * C));
  BnBackwardParamsArgs params;
  params.channels = C;
  params.train = saved.mode == BatchNormMode::Train;
  params.inv_count = static_cast<float>(1.0 / static_cast<double>(saved.count));
  params.affine = gamma != nullptr;
  params.sum_dy = operand(sum_dy);
  params.sum_dyxmu = operand(sum_dyxmu);
  params.inv_std = operand(saved.inv_std);
  params.gamma = operand(gamma);
  params.dgamma = operand(dgamma);
  params.dbeta = operand(dbeta);
  params.coef = operand(coef);
  const cl_kernel params_kernel = ctx.kernel("batchnorm.cl", "bn_backward_params", np.options);
  launch(ctx, params_kernel, {static_cast<std::size_t>(C)}, {np.local}, params.list());
  if (saved.mode == BatchNormMode::Train && saved.global_count > 0) {
    // The batch-statistics path of dx over all processes: the sums of every process, over
    // the values of all of them. dgamma and dbeta above stay this process's.
    BatchNormSync* sync = saved.sync;
    if (!sync) throw Error("batchnorm_backward: saved statistics of all processes without their BatchNormSync");
    const std::vector<float> a = sum_dy.to_host(ctx), b = sum_dyxmu.to_host(ctx);
    const std::size_t n = static_cast<std::size_t>(C);
    std::vector<double> sums(2 * n);
    for (std::size_t c = 0; c < n; ++c) {
      sums[c] = a[c];
      sums[n + c] = b[c];
    }
    sync->allreduce_sum(sums.data(), sums.size());
    std::vector<float> ga(n), gb(n);
    for (std::size_t c = 0; c < n; ++c) {
      ga[c] = static_cast<float>(sums[c]);
      gb[c] = static_cast<float>(sums[n + c]);
    }
    ctx.write(sum_dy.buffer(), ga.data());
    ctx.write(sum_dyxmu.buffer(), gb.data());
    Tensor scratch_g = Tensor::empty(ctx, {C}), scratch_b = Tensor::empty(ctx, {C});
    // The same kernel over the summed sums: its dgamma and dbeta go to scratch, its dx
    // coefficients replace this process's.
    params.train = true;
    params.inv_count = static_cast<float>(1.0 / static_cast<double>(saved.global_count));
    params.dgamma = operand(scratch_g);
    params.dbeta = operand(scratch_b);
    launch(ctx, params_kernel, {static_cast<std::size_t>(C)}, {np.local}, params.list());
  }

  const Rows r = rows_of(l);
  BnBackwardDxArgs dx_args;
  dx_args.width = r.width;
  dx_args.rows = r.rows;
  dx_args.channels = C;
  dx_args.planes = r.planes;
  dx_args.dy = operand(dout);
  dx_args.x = operand(x);
  dx_args.mean = operand(saved.mean);
  dx_args.coef = operand(coef);
  dx_args.dx = operand(dx);
  launch(ctx, ctx.kernel("batchnorm.cl", "bn_backward_dx", np.options),
         {elementwise_items0(r, np), elementwise_items1(r, np)}, {np.tile, np.tile}, dx_args.list());
}

}  // namespace rayonet

#include "core/ops/adam.hpp"

#include <cmath>
#include <initializer_list>
#include <string>

#include "core/ops/kernel_args.hpp"
#include "core/ops/pointwise.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

void adam_step(Context& ctx, Tensor& params, const Tensor& grads, Tensor& m, Tensor& v, std::int64_t step,
               const AdamConfig& config) {
  if (params.empty()) throw Error("adam_step: empty parameter tensor");
  for (const Tensor* t : std::initializer_list<const Tensor*>{&grads, &m, &v})
    if (t->shape() != params.shape())
      throw Error("adam_step: params " + shape_string(params.shape()) + ", grads " + shape_string(grads.shape()) +
                  ", m " + shape_string(m.shape()) + " and v " + shape_string(v.shape()) + " must share one shape");
  if (step < 1) throw Error("adam_step: step must be >= 1, got " + std::to_string(step));
  if (!(config.lr >= 0) || !(config.beta1 >= 0 && config.beta1 < 1) || !(config.beta2 >= 0 && config.beta2 < 1) ||
      !(config.eps >= 0))
    throw Error("adam_step: need lr >= 0, 0 <= beta1, beta2 < 1 and eps >= 0 (lr " + std::to_string(config.lr) +
                ", betas " + std::to_string(config.beta1) + ", " + std::to_string(config.beta2) + ", eps " +
                std::to_string(config.eps) + ")");
  const double t = static_cast<double>(step);
  const double bias1 = 1.0 - std::pow(config.beta1, t);
  const double bias2 = 1.0 - std::pow(config.beta2, t);
  const auto f = [](double x) { return static_cast<float>(x); };
  launch(ctx, ctx.kernel("adam.cl", "adam_step"), {static_cast<std::size_t>(params.numel())},
         {static_cast<std::size_t>(ctx.profile().adam_local)},
         KernelArgs()
             .arg("n", params.numel())
             .arg("beta1", f(config.beta1))
             .arg("one_minus_beta1", f(1 - config.beta1))
             .arg("beta2", f(config.beta2))
             .arg("one_minus_beta2", f(1 - config.beta2))
             .arg("eps", f(config.eps))
             .arg("step_size", f(config.lr / bias1))
             .arg("bias2_sqrt", f(std::sqrt(bias2)))
             .arg("p", params)
             .arg("g", grads)
             .arg("m", m)
             .arg("v", v)
             .list());
}

void zero_grad(Context& ctx, Tensor& grads) {
  if (grads.empty()) throw Error("zero_grad: empty gradient tensor");
  fill(ctx, grads, 0.0f);
}

}  // namespace rayonet

#include "core/ops/normalize.hpp"

#include <string>

#include "core/ops/kernel_args.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

void check(const char* op, const Tensor& x, const Tensor& other, const char* other_name, float eps) {
  if (x.rank() != 2 || x.empty())
    throw Error(std::string(op) + ": x must be a non-empty [rows, cols] matrix, got " + shape_string(x.shape()));
  if (other.shape() != x.shape())
    throw Error(std::string(op) + ": " + other_name + " " + shape_string(other.shape()) + " does not match x " +
                shape_string(x.shape()));
  if (!(eps > 0.0f)) throw Error(std::string(op) + ": eps must be positive, got " + std::to_string(eps));
}

}  // namespace

void l2_normalize_forward(Context& ctx, const Tensor& x, Tensor& y, float eps) {
  check("l2_normalize_forward", x, y, "y", eps);
  launch(ctx, ctx.kernel("normalize.cl", "l2_normalize_forward"), {static_cast<std::size_t>(x.dim(0))}, {64},
         KernelArgs().arg("rows", x.dim(0)).arg("cols", x.dim(1)).arg("eps", eps).arg("x", x).arg("y", y).list());
}

void l2_normalize_backward(Context& ctx, const Tensor& x, const Tensor& dy, Tensor& dx, float eps) {
  check("l2_normalize_backward", x, dy, "dy", eps);
  check("l2_normalize_backward", x, dx, "dx", eps);
  launch(ctx, ctx.kernel("normalize.cl", "l2_normalize_backward"), {static_cast<std::size_t>(x.dim(0))}, {64},
         KernelArgs()
             .arg("rows", x.dim(0))
             .arg("cols", x.dim(1))
             .arg("eps", eps)
             .arg("x", x)
             .arg("dy", dy)
             .arg("dx", dx)
             .list());
}

}  // namespace rayonet

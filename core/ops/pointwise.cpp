#include "core/ops/pointwise.hpp"

#include <string>

#include "core/ops/kernel_args.hpp"
#include "core/ops/vector_items.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

// Work-items per group, from the device profile.
std::size_t local(const Context& ctx) { return static_cast<std::size_t>(ctx.profile().pointwise_local); }

void check_same(const char* op, const Tensor& a, const char* a_name, const Tensor& b, const char* b_name) {
  if (a.empty() || b.empty())
    throw Error(std::string(op) + ": empty tensor (" + a_name + " " + shape_string(a.shape()) + ", " + b_name + " " +
                shape_string(b.shape()) + ")");
  if (a.shape() != b.shape())
    throw Error(std::string(op) + ": shapes differ: " + a_name + " " + shape_string(a.shape()) + ", " + b_name + " " +
                shape_string(b.shape()));
}

std::size_t global(const Tensor& t) { return static_cast<std::size_t>(vector_items(t.numel())); }

}  // namespace

void relu_forward(Context& ctx, const Tensor& x, Tensor& y) {
  check_same("relu_forward", x, "x", y, "y");
  launch(ctx, ctx.kernel("pointwise.cl", "relu_forward"), {global(x)}, {local(ctx)},
         KernelArgs().arg("n", x.numel()).arg("x", x).arg("y", y).list());
}

void relu_backward(Context& ctx, const Tensor& saved, const Tensor& dy, Tensor& dx) {
  check_same("relu_backward", saved, "saved", dy, "dy");
  check_same("relu_backward", dy, "dy", dx, "dx");
  launch(ctx, ctx.kernel("pointwise.cl", "relu_backward"), {global(dy)}, {local(ctx)},
         KernelArgs().arg("n", dy.numel()).arg("saved", saved).arg("dy", dy).arg("dx", dx).list());
}

void relu_backward_sum(Context& ctx, const Tensor& saved, const Tensor& a, const Tensor& b, const Tensor* c,
                       Tensor& dx) {
  check_same("relu_backward_sum", saved, "saved", a, "a");
  check_same("relu_backward_sum", a, "a", b, "b");
  if (c) check_same("relu_backward_sum", a, "a", *c, "c");
  check_same("relu_backward_sum", a, "a", dx, "dx");
  launch(ctx, ctx.kernel("pointwise.cl", "relu_backward_sum"), {global(a)}, {local(ctx)},
         KernelArgs()
             .arg("n", a.numel())
             .arg("saved", saved)
             .arg("a", a)
             .arg("b", b)
             .arg("c", operand(c))
             .arg("dx", dx)
             .list());
}

void add_forward(Context& ctx, const Tensor& a, const Tensor& b, Tensor& out) {
  check_same("add_forward", a, "a", b, "b");
  check_same("add_forward", a, "a", out, "out");
  launch(ctx, ctx.kernel("pointwise.cl", "add"), {global(a)}, {local(ctx)},
         KernelArgs().arg("n", a.numel()).arg("a", a).arg("b", b).arg("out", out).list());
}

void add_inplace(Context& ctx, Tensor& y, const Tensor& x, float alpha) {
  check_same("add_inplace", y, "y", x, "x");
  launch(ctx, ctx.kernel("pointwise.cl", "axpy"), {global(x)}, {local(ctx)},
         KernelArgs().arg("n", x.numel()).arg("alpha", alpha).arg("x", x).arg("y", y).list());
}

void scale_forward(Context& ctx, const Tensor& x, float alpha, Tensor& y) {
  check_same("scale_forward", x, "x", y, "y");
  launch(ctx, ctx.kernel("pointwise.cl", "scale"), {global(x)}, {local(ctx)},
         KernelArgs().arg("n", x.numel()).arg("alpha", alpha).arg("x", x).arg("y", y).list());
}

void fill(Context& ctx, Tensor& t, float value) {
  if (t.empty()) throw Error("fill: empty tensor " + shape_string(t.shape()));
  ctx.fill(t.buffer(), value);
}

}  // namespace rayonet

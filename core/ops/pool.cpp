#include "core/ops/pool.hpp"

#include <string>

#include "core/ops/int_cast.hpp"
#include "core/ops/kernel_args.hpp"
#include "core/ops/nchw_checks.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

using detail::check_nchw;
using detail::check_shape;

// Work-groups of 64 work-items: 16 x 4 (columns x rows) where a kernel indexes an image plane in
// 2-D, so that no index needs a division; 64 x 1 otherwise.
constexpr std::size_t kLocal = 64, kLocalX = 16, kLocalY = 4;

// The output shape of a max pool over x_shape, after checking both.
Shape maxpool_output_shape(const char* op, const Shape& x_shape, const MaxPool2dParams& p) {
  check_nchw(op, "input", x_shape);
  if (p.kernel < 1 || p.stride < 1 || p.padding < 0 || p.padding > p.kernel / 2)
    throw Error(std::string(op) + ": invalid parameters kernel " + std::to_string(p.kernel) + ", stride " +
                std::to_string(p.stride) + ", padding " + std::to_string(p.padding) +
                " (need kernel >= 1, stride >= 1, 0 <= padding <= kernel / 2)");
  const std::int64_t span_h = x_shape[2] + 2 * p.padding - p.kernel, span_w = x_shape[3] + 2 * p.padding - p.kernel;
  if (span_h < 0 || span_w < 0)
    throw Error(std::string(op) + ": kernel " + std::to_string(p.kernel) + " does not fit input " +
                shape_string(x_shape) + " with padding " + std::to_string(p.padding));
  return {x_shape[0], x_shape[1], span_h / p.stride + 1, span_w / p.stride + 1};
}

// ResNet's stem pool has its own vectorised kernels (kernels/pool.cl), one work-item per
// output row and plane (groups along the rows only: the kernels do not bound the planes),
// where the device profile asks for them.
bool row_kernels(const Context& ctx, const MaxPool2dParams& p) {
  return ctx.profile().pool_row_kernels && p.kernel == 3 && p.stride == 2 && p.padding == 1;
}

std::string pool_options(const MaxPool2dParams& p) {
  return "-DPOOL_K=" + std::to_string(p.kernel) + " -DPOOL_STRIDE=" + std::to_string(p.stride) +
         " -DPOOL_PAD=" + std::to_string(p.padding);
}

// The global pools read no pooling constant: they take the default max pool's program (the
// stem's), so a network compiles pool.cl once.
std::string global_pool_options() { return pool_options(MaxPool2dParams{}); }

// A max pool pass: the row kernel `rows_kernel` over (output row, plane) where row_kernels
// holds, else `pixel_kernel` with a work-item per pixel of `pixels` ([N, C, H, W]).
void launch_max_pool(Context& ctx, const MaxPool2dParams& params, const char* rows_kernel, const char* pixel_kernel,
                     const Shape& ys, const Shape& pixels, const std::vector<KernelArg>& args) {
  const std::string options = pool_options(params);
  if (row_kernels(ctx, params))
    launch(ctx, ctx.kernel("pool.cl", rows_kernel, options), {to_size(ys[2]), to_size(ys[0] * ys[1])}, {kLocalX, 1},
           args);
  else
    launch(ctx, ctx.kernel("pool.cl", pixel_kernel, options),
           {to_size(pixels[3]), to_size(pixels[2]), to_size(pixels[0] * pixels[1])}, {kLocalX, kLocalY, 1}, args);
}

}  // namespace

MaxPool2dResult maxpool2d_forward(Context& ctx, const Tensor& x, const MaxPool2dParams& params) {
  const Shape ys = maxpool_output_shape("maxpool2d_forward", x.shape(), params);
  MaxPool2dResult r;
  r.output = Tensor::empty(ctx, ys);
  r.indices = ctx.alloc<int>(to_size(shape_numel(ys)));
  const std::vector<KernelArg> args = KernelArgs()
                                          .arg("H", x.dim(2))
                                          .arg("W", x.dim(3))
                                          .arg("OH", ys[2])
                                          .arg("OW", ys[3])
                                          .arg("x", x)
                                          .arg("y", r.output)
                                          .arg("idx", operand(r.indices))
                                          .list();
  launch_max_pool(ctx, params, "maxpool2d_forward_3x3s2", "maxpool2d_forward", ys, ys, args);
  return r;
}

Tensor maxpool2d_backward(Context& ctx, const Tensor& dy, const Buffer<int>& indices, const Shape& x_shape,
                          const MaxPool2dParams& params, const MaxPoolBackwardEpilogue& epilogue) {
  constexpr const char* op = "maxpool2d_backward";
  const Shape ys = maxpool_output_shape(op, x_shape, params);
  check_shape(op, "dy", dy.shape(), ys);
  if (static_cast<std::int64_t>(indices.size()) != dy.numel())
    throw Error(std::string(op) + ": " + std::to_string(indices.size()) + " indices for dy " +
                shape_string(dy.shape()));
  if (epilogue.add) check_shape(op, "add", epilogue.add->shape(), x_shape);
  if (epilogue.relu_output) check_shape(op, "relu_output", epilogue.relu_output->shape(), x_shape);
  Tensor dx = Tensor::empty(ctx, x_shape);
  const std::vector<KernelArg> args = KernelArgs()
                                          .arg("H", x_shape[2])
                                          .arg("W", x_shape[3])
                                          .arg("OH", ys[2])
                                          .arg("OW", ys[3])
                                          .arg("dy", dy)
                                          .arg("idx", operand(indices))
                                          .arg("add", operand(epilogue.add))
                                          .arg("relu_out", operand(epilogue.relu_output))
                                          .arg("dx", dx)
                                          .list();
  launch_max_pool(ctx, params, "maxpool2d_backward_3x3s2", "maxpool2d_backward", ys, x_shape, args);
  return dx;
}

Tensor global_avgpool_forward(Context& ctx, const Tensor& x) {
  check_nchw("global_avgpool_forward", "input", x.shape());
  const std::int64_t planes = x.dim(0) * x.dim(1);
  Tensor y = Tensor::empty(ctx, {x.dim(0), x.dim(1)});
  launch(ctx, ctx.kernel("pool.cl", "global_avgpool_forward", global_pool_options()), {to_size(planes)}, {kLocal},
         KernelArgs().arg("planes", planes).arg("HW", x.dim(2) * x.dim(3)).arg("x", x).arg("y", y).list());
  return y;
}

Tensor global_avgpool_backward(Context& ctx, const Tensor& dy, const Shape& x_shape) {
  constexpr const char* op = "global_avgpool_backward";
  check_nchw(op, "input", x_shape);
  check_shape(op, "dy", dy.shape(), {x_shape[0], x_shape[1]});
  const std::int64_t planes = x_shape[0] * x_shape[1], hw = x_shape[2] * x_shape[3];
  Tensor dx = Tensor::empty(ctx, x_shape);
  launch(ctx, ctx.kernel("pool.cl", "global_avgpool_backward", global_pool_options()), {to_size(hw), to_size(planes)}, {kLocal, 1},
         KernelArgs().arg("planes", planes).arg("HW", hw).arg("dy", dy).arg("dx", dx).list());
  return dx;
}

}  // namespace rayonet

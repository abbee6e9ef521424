#include "core/ops/upsample.hpp"

#include <string>

namespace rayonet {

namespace {

struct Sizes {
  int in_h, in_w, out_h, out_w;
};

// Checks an input/output pair of non-empty NCHW maps that differ only in H and W.
Sizes check(const char* op, const Tensor& in, const Tensor& out) {
  if (in.rank() != 4 || out.rank() != 4)
    throw Error(std::string(op) + ": NCHW tensors expected, got " + shape_string(in.shape()) + " and " +
                shape_string(out.shape()));
  if (in.empty() || out.empty())
    throw Error(std::string(op) + ": empty tensor (" + shape_string(in.shape()) + ", " + shape_string(out.shape()) +
                ")");
  if (in.dim(0) != out.dim(0) || in.dim(1) != out.dim(1))
    throw Error(std::string(op) + ": batch and channels differ: " + shape_string(in.shape()) + " vs " +
                shape_string(out.shape()));
  return {static_cast<int>(in.dim(2)), static_cast<int>(in.dim(3)), static_cast<int>(out.dim(2)),
          static_cast<int>(out.dim(3))};
}

// align_corners=True ratio, in float like PyTorch's area_pixel_compute_scale.
float scale(int in, int out) { return out > 1 ? static_cast<float>(in - 1) / static_cast<float>(out - 1) : 0.0f; }

std::size_t planes(const Tensor& t) { return static_cast<std::size_t>(t.dim(0) * t.dim(1)); }

}  // namespace

namespace {

void upsample(Context& ctx, const char* op, const Tensor& x, Tensor& y, bool accumulate) {
  const Sizes s = check(op, x, y);
  ctx.launch(ctx.kernel("upsample.cl", "upsample_bilinear_forward"),
             {static_cast<std::size_t>(s.out_w), static_cast<std::size_t>(s.out_h), planes(y)}, {16, 4, 1}, s.in_h,
             s.in_w, s.out_h, s.out_w, scale(s.in_h, s.out_h), scale(s.in_w, s.out_w), x.buffer(), x.offset(),
             y.buffer(), y.offset(), accumulate ? 1 : 0);
}

}  // namespace

void upsample_bilinear_forward(Context& ctx, const Tensor& x, Tensor& y) {
  upsample(ctx, "upsample_bilinear_forward", x, y, false);
}

void upsample_bilinear_accumulate(Context& ctx, const Tensor& x, Tensor& y) {
  upsample(ctx, "upsample_bilinear_accumulate", x, y, true);
}

void upsample_bilinear_backward(Context& ctx, const Tensor& dy, Tensor& dx) {
  const Sizes s = check("upsample_bilinear_backward", dx, dy);
  ctx.launch(ctx.kernel("upsample.cl", "upsample_bilinear_backward"),
             {static_cast<std::size_t>(s.in_w), static_cast<std::size_t>(s.in_h), planes(dx)}, {16, 4, 1}, s.in_h,
             s.in_w, s.out_h, s.out_w, scale(s.in_h, s.out_h), scale(s.in_w, s.out_w), dy.buffer(), dy.offset(),
             dx.buffer(), dx.offset());
}

}  // namespace rayonet

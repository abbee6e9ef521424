#include "core/ops/upsample.hpp"

#include <string>
#include <vector>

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

void upsample_bilinear_forward(Context& ctx, const Tensor& x, Tensor& y) {
  const Sizes s = check("upsample_bilinear_forward", x, y);
  ctx.launch(ctx.kernel("upsample.cl", "upsample_bilinear_forward"),
             {static_cast<std::size_t>(s.out_w), static_cast<std::size_t>(s.out_h), planes(y)}, {16, 4, 1}, s.in_h,
             s.in_w, s.out_h, s.out_w, scale(s.in_h, s.out_h), scale(s.in_w, s.out_w), x.buffer(), x.offset(),
             y.buffer(), y.offset());
}

void upsample_bilinear_accumulate(Context& ctx, const std::vector<Tensor>& xs, Tensor& y) {
  const char* op = "upsample_bilinear_accumulate";
  if (xs.empty() || xs.size() > 3)
    throw Error(std::string(op) + ": takes 1 to 3 sources, got " + std::to_string(xs.size()));
  std::vector<Sizes> sizes;
  for (const Tensor& x : xs) sizes.push_back(check(op, x, y));
  // Absent sources are 0 x 0 and reuse the first's buffer (the kernel skips them).
  struct Source {
    int h = 0, w = 0;
    float sh = 0, sw = 0;
    const Tensor* x;
  };
  std::vector<Source> src(3, Source{0, 0, 0.0f, 0.0f, &xs[0]});
  for (std::size_t i = 0; i < xs.size(); ++i)
    src[i] = {sizes[i].in_h, sizes[i].in_w, scale(sizes[i].in_h, sizes[i].out_h), scale(sizes[i].in_w, sizes[i].out_w),
              &xs[i]};
  const Sizes& o = sizes[0];
  ctx.launch(ctx.kernel("upsample.cl", "upsample_bilinear_accumulate3"),
             {static_cast<std::size_t>(o.out_w), static_cast<std::size_t>(o.out_h), planes(y)}, {16, 4, 1}, o.out_h,
             o.out_w, src[0].h, src[0].w, src[0].sh, src[0].sw, src[0].x->buffer(), src[0].x->offset(), src[1].h,
             src[1].w, src[1].sh, src[1].sw, src[1].x->buffer(), src[1].x->offset(), src[2].h, src[2].w, src[2].sh,
             src[2].sw, src[2].x->buffer(), src[2].x->offset(), y.buffer(), y.offset());
}

void upsample_bilinear_backward(Context& ctx, const Tensor& dy, Tensor& dx) {
  const Sizes s = check("upsample_bilinear_backward", dx, dy);
  ctx.launch(ctx.kernel("upsample.cl", "upsample_bilinear_backward"),
             {static_cast<std::size_t>(s.in_w), static_cast<std::size_t>(s.in_h), planes(dx)}, {16, 4, 1}, s.in_h,
             s.in_w, s.out_h, s.out_w, scale(s.in_h, s.out_h), scale(s.in_w, s.out_w), dy.buffer(), dy.offset(),
             dx.buffer(), dx.offset());
}

}  // namespace rayonet

#include "core/ops/upsample.hpp"

#include <string>
#include <vector>

#include "core/ops/int_cast.hpp"
#include "core/ops/kernel_args.hpp"
#include "core/ops/vector_items.hpp"
#include "runtime/kernel_launch.hpp"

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

void upsample_bilinear_accumulate(Context& ctx, const std::vector<Tensor>& xs, Tensor& y) {
  const char* op = "upsample_bilinear_accumulate";
  if (xs.empty() || xs.size() > 3)
    throw Error(std::string(op) + ": takes 1 to 3 sources, got " + std::to_string(xs.size()));
  std::vector<Sizes> sizes;
  for (const Tensor& x : xs) sizes.push_back(check(op, x, y));
  const Sizes& o = sizes[0];
  const auto z = to_size;
  // x pass: each source resized along x to the output width, in_h rows per plane.
  struct Rows {
    int h = 0;
    float sh = 0;
    Tensor t;
  };
  std::vector<Rows> rows(3);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const Sizes& s = sizes[i];
    rows[i] = {s.in_h, scale(s.in_h, s.out_h), Tensor::empty(ctx, {xs[i].dim(0), xs[i].dim(1), s.in_h, s.out_w})};
    launch(ctx, ctx.kernel("upsample.cl", "upsample_rows"), {z(vector_items(s.out_w)), z(s.in_h), planes(y)},
           {4, 16, 1},
           KernelArgs()
               .arg("in_h", s.in_h)
               .arg("in_w", s.in_w)
               .arg("out_w", s.out_w)
               .arg("scale_w", scale(s.in_w, s.out_w))
               .arg("x", xs[i])
               .arg("t", rows[i].t)
               .list());
  }
  for (std::size_t i = xs.size(); i < 3; ++i) rows[i] = {0, 0.0f, rows[0].t};  // absent: 0 rows, skipped
  // y pass, the three sums in one pass over y.
  launch(ctx, ctx.kernel("upsample.cl", "upsample_columns_accumulate3"),
         {z(vector_items(o.out_w)), z(o.out_h), planes(y)}, {4, 16, 1},
         KernelArgs()
             .arg("out_h", o.out_h)
             .arg("out_w", o.out_w)
             .arg("a_h", rows[0].h)
             .arg("a_sh", rows[0].sh)
             .arg("a", rows[0].t)
             .arg("b_h", rows[1].h)
             .arg("b_sh", rows[1].sh)
             .arg("b", rows[1].t)
             .arg("c_h", rows[2].h)
             .arg("c_sh", rows[2].sh)
             .arg("c", rows[2].t)
             .arg("y", y)
             .list());
}

}  // namespace rayonet

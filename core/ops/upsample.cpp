#include "core/ops/upsample.hpp"

#include <string>
#include <vector>

#include "core/ops/int_cast.hpp"
#include "core/ops/kernel_args.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

struct Sizes {
  int in_h, in_w, out_h, out_w;
};

// Checks an input/output pair of non-empty NHWC maps that differ only in H and W.
Sizes check(const char* op, const Tensor& in, const Tensor& out) {
  if (in.rank() != 4 || out.rank() != 4)
    throw Error(std::string(op) + ": NHWC tensors expected, got " + shape_string(in.shape()) + " and " +
                shape_string(out.shape()));
  if (in.empty() || out.empty())
    throw Error(std::string(op) + ": empty tensor (" + shape_string(in.shape()) + ", " + shape_string(out.shape()) +
                ")");
  if (in.dim(0) != out.dim(0) || in.dim(3) != out.dim(3))
    throw Error(std::string(op) + ": batch and channels differ: " + shape_string(in.shape()) + " vs " +
                shape_string(out.shape()));
  return {static_cast<int>(in.dim(1)), static_cast<int>(in.dim(2)), static_cast<int>(out.dim(1)),
          static_cast<int>(out.dim(2))};
}

// align_corners=True ratio, in float like PyTorch's area_pixel_compute_scale.
float scale(int in, int out) { return out > 1 ? static_cast<float>(in - 1) / static_cast<float>(out - 1) : 0.0f; }

}  // namespace

void upsample_bilinear_accumulate(Context& ctx, const std::vector<Tensor>& xs, Tensor& y) {
  const char* op = "upsample_bilinear_accumulate";
  if (xs.empty() || xs.size() > 3)
    throw Error(std::string(op) + ": takes 1 to 3 sources, got " + std::to_string(xs.size()));
  std::vector<Sizes> sizes;
  for (const Tensor& x : xs) sizes.push_back(check(op, x, y));
  const Sizes& o = sizes[0];
  KernelArgs args;
  args.arg("out_h", o.out_h).arg("out_w", o.out_w).arg("channels", y.dim(3));
  // The kernel's names of each source's arguments (a_h, a_w, ..., then b_*, c_*).
  static const char* const kNames[3][5] = {{"a_h", "a_w", "a_sh", "a_sw", "a"},
                                           {"b_h", "b_w", "b_sh", "b_sw", "b"},
                                           {"c_h", "c_w", "c_sh", "c_sw", "c"}};
  for (std::size_t i = 0; i < 3; ++i) {
    // An absent source has 0 rows (the kernel skips it) and stands on the first one's buffer.
    const bool given = i < xs.size();
    const Sizes s = given ? sizes[i] : Sizes{0, 0, 0, 0};
    const char* const* name = kNames[i];
    args.arg(name[0], s.in_h)
        .arg(name[1], s.in_w)
        .arg(name[2], scale(s.in_h, o.out_h))
        .arg(name[3], scale(s.in_w, o.out_w))
        .arg(name[4], given ? xs[i] : xs[0]);
  }
  args.arg("y", y);
  launch(ctx, ctx.kernel("upsample.cl", "upsample_accumulate3_nhwc"),
         {to_size(o.out_w), to_size(o.out_h), to_size(y.dim(0))}, {16, 4, 1}, args.list());
}

}  // namespace rayonet

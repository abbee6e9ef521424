#include "core/ops/reduce.hpp"

#include <algorithm>
#include <initializer_list>
#include <string>
#include <utility>

#include "core/ops/int_cast.hpp"
#include "core/ops/kernel_args.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

constexpr int kValuesPerItem = 2048;  // values one first-pass work-item reduces, about

// From the device profile: LANES and VEC of kernels/reduce.cl (the planes kernels run `lanes`
// work-items per group, and every load is a vector of `vec` floats); rows kernels run in
// groups of rows_local x rows_local work-items; with `group` a planes group writes one
// partial per channel instead of one per work-item.
struct ReduceParams {
  int lanes, vec;
  std::size_t rows_local;
  bool group;
  std::string options;
};

ReduceParams reduce_params(const Context& ctx) {
  const DeviceProfile& p = ctx.profile();
  return {p.reduce_lanes, p.reduce_vec, static_cast<std::size_t>(p.reduce_rows_local), p.reduce_group != 0,
          reduce_options(p)};
}

std::int64_t ceil_div(std::int64_t a, std::int64_t b) { return (a + b - 1) / b; }

void check_layout(const char* op, const ChannelLayout& l) {
  if (l.outer <= 0 || l.channels <= 0 || l.inner <= 0)
    throw Error(std::string(op) + ": empty layout [" + std::to_string(l.outer) + ", " + std::to_string(l.channels) +
                ", " + std::to_string(l.inner) + "]");
}

void check_data(const char* op, const char* name, const Tensor& t, const ChannelLayout& l) {
  if (t.numel() != l.numel())
    throw Error(std::string(op) + ": " + name + " " + shape_string(t.shape()) + " has " + std::to_string(t.numel()) +
                " values, the layout [" + std::to_string(l.outer) + ", " + std::to_string(l.channels) + ", " +
                std::to_string(l.inner) + "] needs " + std::to_string(l.numel()));
}

void check_vector(const char* op, const char* name, const Tensor& t, std::int64_t n) {
  if (t.rank() != 1 || t.dim(0) != n)
    throw Error(std::string(op) + ": " + name + " must be [" + std::to_string(n) + "], got " + shape_string(t.shape()));
}

// How the first pass splits the layout: rows kernels (inner == 1) take `block` rows of vec
// columns per work-item, planes kernels `block` images per group of `lanes` work-items
// (`groups` groups per channel); `parts` partials per channel.
struct Split {
  bool rows = false;
  std::int64_t block = 0, groups = 0, parts = 0;
};

Split split(const ChannelLayout& l, const ReduceParams& rp) {
  Split s;
  s.rows = l.inner == 1;
  if (s.rows) {
    s.block = kValuesPerItem / rp.vec;
    s.parts = ceil_div(l.outer, s.block);
  } else {
    const std::int64_t per_plane = ceil_div(l.inner, rp.lanes * rp.vec) * rp.vec;  // values of a plane per work-item
    s.block = std::max<std::int64_t>(1, ceil_div(kValuesPerItem, per_plane));
    s.groups = ceil_div(l.outer, s.block);
    s.parts = rp.group ? s.groups : s.groups * rp.lanes;
  }
  return s;
}

// The first pass of both reductions, the kernel <reduction>_rows_partial or
// <reduction>_planes_partial as `s` splits the layout: the inputs (named as the kernel names
// them, in its order) into `parts` partials per channel in part.
void partial_pass(Context& ctx, const ReduceParams& rp, const std::string& reduction, const ChannelLayout& l,
                  const Split& s, std::initializer_list<std::pair<const char*, const Tensor*>> inputs,
                  const Buffer<float>& part) {
  const auto u = to_size;
  const std::int64_t C = l.channels;
  KernelArgs args;
  if (s.rows)
    args.arg("R", l.outer).arg("C", C).arg("rows_per_block", s.block);
  else
    args.arg("N", l.outer).arg("C", C).arg("HW", l.inner).arg("planes_per_block", s.block);
  args.arg("parts", s.parts);
  for (const auto& [name, t] : inputs) args.arg(name, *t);
  args.arg("part", operand(part));
  if (s.rows)
    launch(ctx, ctx.kernel("reduce.cl", reduction + "_rows_partial", rp.options), {u(ceil_div(C, rp.vec)), u(s.parts)},
           {rp.rows_local, rp.rows_local}, args.list());
  else
    launch(ctx, ctx.kernel("reduce.cl", reduction + "_planes_partial", rp.options), {u(rp.lanes), u(C), u(s.groups)},
           {u(rp.lanes), 1, 1}, args.list());
}

}  // namespace

std::string reduce_options(const DeviceProfile& profile) {
  std::string options =
      "-DLANES=" + std::to_string(profile.reduce_lanes) + " -DVEC=" + std::to_string(profile.reduce_vec);
  if (profile.reduce_group) options += " -DGROUP_REDUCE=1";
  return options;
}

ChannelLayout rows_layout(const Tensor& x) {
  if (x.rank() != 2) throw Error("rows_layout: expected [R, C], got " + shape_string(x.shape()));
  return {x.dim(0), x.dim(1), 1};
}

ChannelLayout nchw_layout(const Tensor& x) {
  if (x.rank() != 4) throw Error("nchw_layout: expected [N, C, H, W], got " + shape_string(x.shape()));
  return {x.dim(0), x.dim(1), x.dim(2) * x.dim(3)};
}

void channel_moments(Context& ctx, const Tensor& x, const ChannelLayout& l, Tensor& mean, Tensor& var) {
  const ReduceParams rp = reduce_params(ctx);
  const char* op = "channel_moments";
  check_layout(op, l);
  check_data(op, "x", x, l);
  check_vector(op, "mean", mean, l.channels);
  check_vector(op, "var", var, l.channels);

  const Split s = split(l, rp);
  const std::int64_t C = l.channels;
  Buffer<float> part = ctx.alloc<float>(static_cast<std::size_t>(3 * s.parts * C));
  partial_pass(ctx, rp, "moments", l, s, {{"x", &x}}, part);
  launch(ctx, ctx.kernel("reduce.cl", "moments_merge", rp.options), {to_size(C)}, {to_size(rp.lanes)},
         KernelArgs()
             .arg("W", C)
             .arg("parts", s.parts)
             .arg("part", operand(part))
             .arg("mean", mean)
             .arg("var", var)
             .list());
}

void channel_sums(Context& ctx, const Tensor& a, const Tensor& b, const Tensor& shift, const ChannelLayout& l,
                  Tensor& sum_a, Tensor& sum_ab) {
  const ReduceParams rp = reduce_params(ctx);
  const char* op = "channel_sums";
  check_layout(op, l);
  check_data(op, "a", a, l);
  check_data(op, "b", b, l);
  check_vector(op, "shift", shift, l.channels);
  check_vector(op, "sum_a", sum_a, l.channels);
  check_vector(op, "sum_ab", sum_ab, l.channels);

  const Split s = split(l, rp);
  const std::int64_t C = l.channels;
  Buffer<float> part = ctx.alloc<float>(static_cast<std::size_t>(2 * s.parts * C));
  partial_pass(ctx, rp, "sums", l, s, {{"a", &a}, {"b", &b}, {"shift", &shift}}, part);
  merge_sums(ctx, part, s.parts, C, sum_a, sum_ab);
}

void merge_sums(Context& ctx, const Buffer<float>& partials, std::int64_t parts, std::int64_t width, Tensor& out_a,
                Tensor& out_b) {
  const ReduceParams rp = reduce_params(ctx);
  if (parts <= 0 || width <= 0)
    throw Error("merge_sums: empty partials (" + std::to_string(parts) + " x " + std::to_string(width) + ")");
  if (static_cast<std::int64_t>(partials.size()) < 2 * parts * width)
    throw Error("merge_sums: " + std::to_string(partials.size()) + " floats cannot hold two " + std::to_string(parts) +
                " x " + std::to_string(width) + " arrays");
  if (out_a.numel() != width || out_b.numel() != width)
    throw Error("merge_sums: outputs must have " + std::to_string(width) + " values, got " +
                shape_string(out_a.shape()) + " and " + shape_string(out_b.shape()));
  launch(ctx, ctx.kernel("reduce.cl", "sums_merge", rp.options), {to_size(width)}, {to_size(rp.lanes)},
         KernelArgs()
             .arg("W", width)
             .arg("parts", parts)
             .arg("part", operand(partials))
             .arg("out_a", out_a)
             .arg("out_b", out_b)
             .list());
}

}  // namespace rayonet

#include "core/ops/concat.hpp"

#include <string>

#include "core/ops/kernel_args.hpp"
#include "core/ops/vector_items.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

// The layout both forms share: `rows` blocks (matrix rows or images); part i owns `width[i]`
// contiguous values of each block, starting `start[i]` values into the whole's block of
// `total`.
struct Layout {
  std::int64_t rows = 0, total = 0;
  std::vector<std::int64_t> width, start;
};

// Both forms concatenate along dimension 1 (matrix columns, NCHW channels): parts of rank
// `rank` must agree with the whole on every other dimension, and their dimension 1 must add up
// to the whole's. Throws before anything is enqueued.
Layout check(const char* op, const std::vector<Tensor>& parts, const Tensor& whole, int rank) {
  if (parts.empty()) throw Error(std::string(op) + ": no parts");
  if (whole.rank() != rank || whole.empty())
    throw Error(std::string(op) + ": the concatenated tensor must be non-empty with rank " + std::to_string(rank) +
                ", got " + shape_string(whole.shape()));
  Layout l;
  l.rows = whole.dim(0);
  l.total = whole.numel() / l.rows;
  const std::int64_t inner = l.total / whole.dim(1);  // values per channel (1 for matrices)
  std::int64_t sum = 0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const Tensor& p = parts[i];
    Shape expect = whole.shape();
    if (p.rank() == rank) expect[1] = p.dim(1);
    if (p.rank() != rank || p.shape() != expect || p.empty())
      throw Error(std::string(op) + ": part " + std::to_string(i) + " " + shape_string(p.shape()) +
                  " does not fit the concatenated " + shape_string(whole.shape()) + " along dimension 1");
    l.start.push_back(sum * inner);
    l.width.push_back(p.dim(1) * inner);
    sum += p.dim(1);
  }
  if (sum != whole.dim(1))
    throw Error(std::string(op) + ": parts add up to " + std::to_string(sum) +
                " along dimension 1, the concatenated tensor has " + std::to_string(whole.dim(1)));
  return l;
}

void concat(Context& ctx, const char* op, const std::vector<Tensor>& parts, Tensor& out, int rank) {
  const Layout l = check(op, parts, out, rank);
  for (std::size_t i = 0; i < parts.size(); ++i)
    copy_blocks(ctx, 1, l.rows, l.width[i], parts[i], 0, l.width[i], 0, out, l.start[i], l.total, 0);
}

void split(Context& ctx, const char* op, const Tensor& dout, std::vector<Tensor>& dparts, int rank) {
  const Layout l = check(op, dparts, dout, rank);
  for (std::size_t i = 0; i < dparts.size(); ++i)
    copy_blocks(ctx, 1, l.rows, l.width[i], dout, l.start[i], l.total, 0, dparts[i], 0, l.width[i], 0);
}

}  // namespace

void copy_blocks(Context& ctx, std::int64_t batch, std::int64_t rows, std::int64_t cols, const Tensor& src,
                 std::int64_t src_off, std::int64_t src_ld, std::int64_t src_batch, const Tensor& dst,
                 std::int64_t dst_off, std::int64_t dst_ld, std::int64_t dst_batch) {
  launch(ctx, ctx.kernel("concat.cl", "copy_block"),
         {static_cast<std::size_t>(vector_items(cols)), static_cast<std::size_t>(rows), static_cast<std::size_t>(batch)},
         {8, 8, 1},
         KernelArgs()
             .arg("rows", rows)
             .arg("cols", cols)
             .arg("src", operand(src, src_off))
             .arg("src_ld", src_ld)
             .arg("src_batch", src_batch)
             .arg("dst", operand(dst, dst_off))
             .arg("dst_ld", dst_ld)
             .arg("dst_batch", dst_batch)
             .list());
}

void concat_columns_forward(Context& ctx, const std::vector<Tensor>& parts, Tensor& out) {
  concat(ctx, "concat_columns_forward", parts, out, 2);
}

void concat_columns_backward(Context& ctx, const Tensor& dout, std::vector<Tensor>& dparts) {
  split(ctx, "concat_columns_backward", dout, dparts, 2);
}

}  // namespace rayonet

// Concatenation and its backward, splitting, along the last dimension of row-major matrices:
// [R, a_0], [R, a_1], ... -> [R, sum a_i] (e.g. p [R, 2] and C_p [R, 256] -> [R, 258]).
// Parts keep their order. The backward writes each part's slice of the gradient into the
// corresponding tensor of dparts (overwritten), whose shapes are those of the parts.
#pragma once

#include <cstdint>
#include <vector>

#include "core/tensor.hpp"

namespace rayonet {

void concat_columns_forward(Context& ctx, const std::vector<Tensor>& parts, Tensor& out);
void concat_columns_backward(Context& ctx, const Tensor& dout, std::vector<Tensor>& dparts);

// The copy both use, for `batch` blocks of rows x cols floats between strided row-major
// layouts: dst[dst_off + b * dst_batch + r * dst_ld + c] = src[src_off + b * src_batch +
// r * src_ld + c].
void copy_blocks(Context& ctx, std::int64_t batch, std::int64_t rows, std::int64_t cols, const Tensor& src,
                 std::int64_t src_off, std::int64_t src_ld, std::int64_t src_batch, const Tensor& dst,
                 std::int64_t dst_off, std::int64_t dst_ld, std::int64_t dst_batch);

}  // namespace rayonet

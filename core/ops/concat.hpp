// Concatenation and its backward, splitting, along the last dimension of row-major matrices:
// [R, a_0], [R, a_1], ... -> [R, sum a_i] (e.g. p [R, 2] and C_p [R, 256] -> [R, 258]).
// Parts keep their order. The backward writes each part's slice of the gradient into the
// corresponding tensor of dparts (overwritten), whose shapes are those of the parts.
#pragma once

#include <vector>

#include "core/tensor.hpp"

namespace rayonet {

void concat_columns_forward(Context& ctx, const std::vector<Tensor>& parts, Tensor& out);
void concat_columns_backward(Context& ctx, const Tensor& dout, std::vector<Tensor>& dparts);

}  // namespace rayonet

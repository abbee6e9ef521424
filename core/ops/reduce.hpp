// Deterministic per-channel reductions (two passes, fixed order): the same input gives
// bitwise-identical output on every run. Used by the batch-norm family for its statistics
// and for the parameter gradients of its backward pass.
#pragma once

#include <cstdint>
#include <string>

#include "core/tensor.hpp"
#include "runtime/device_profile.hpp"

namespace rayonet {

// The -D options kernels/reduce.cl is compiled with on a device of profile `profile` (also the
// prebuilt lists' of core/model/network_programs.cpp): LANES and VEC, and GROUP_REDUCE=1 when
// reduce_group is on. The cpu profile's string is the one it had before the group reduction
// existed ("-DLANES=64 -DVEC=8").
std::string reduce_options(const DeviceProfile& profile);

// A tensor seen as [outer, channels, inner] and reduced per channel over outer and inner:
// NCHW images are [N, C, H*W], row-major ray batches [R, C] are [R, C, 1].
struct ChannelLayout {
  std::int64_t outer = 0, channels = 0, inner = 0;
  std::int64_t count() const { return outer * inner; }  // values per channel
  std::int64_t numel() const { return outer * channels * inner; }
};
ChannelLayout rows_layout(const Tensor& x);  // x must be [R, C]
ChannelLayout nchw_layout(const Tensor& x);  // x must be [N, C, H, W]

// mean[c] and the biased variance var[c] (mean squared deviation) of channel c. Each block's
// partial (count, mean, M2) comes from sums shifted by the block's first value; the partials
// are merged in block order with Chan's update. mean and var are [C].
void channel_moments(Context& ctx, const Tensor& x, const ChannelLayout& layout, Tensor& mean, Tensor& var);

// sum_a[c] = sum of a over channel c, sum_ab[c] = sum of a * (b - shift[c]) over channel c.
// a and b have the layout; shift, sum_a, sum_ab are [C]. With a = b = x and shift = 0 this is
// the sum and the sum of squares; batch-norm backward uses a = dy, b = x, shift = mean.
void channel_sums(Context& ctx, const Tensor& a, const Tensor& b, const Tensor& shift, const ChannelLayout& layout,
                  Tensor& sum_a, Tensor& sum_ab);

// The fixed-order second pass for ops that write their own sums partials: two [parts, width]
// arrays at the start of partials (as sums_*_partial in kernels/reduce.cl write them);
// out_a[j] = sum over p of the first array's [p, j], out_b the same for the second.
void merge_sums(Context& ctx, const Buffer<float>& partials, std::int64_t parts, std::int64_t width, Tensor& out_a,
                Tensor& out_b);

}  // namespace rayonet

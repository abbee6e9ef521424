// 3x3 stride-1 convolutions by Winograd's F(2x2, 3x3) (kernels/conv2d_winograd.cl): the input
// cut into 4x4 patches a 2x2 tile of output apart, each patch and each kernel transformed, 16
// GEMMs of depth Cin over the tiles (2.25x fewer multiply-adds than im2col's one of depth
// 9 Cin), and each 4x4 product transformed back into its 2x2 output pixels; the weight
// gradient by the same transforms. conv2d_forward, conv2d_backward_data and
// conv2d_backward_weights take this path on their own where winograd_applies; inference,
// whose weights do not change, transforms them once (WinogradWeights) and calls
// winograd_forward itself. The results differ from the direct convolution's by rounding only
// (the transforms add and halve; about 1e-6 relative at the network's sizes), and are bitwise
// reproducible.
#pragma once

#include <cstdint>

#include "core/ops/conv2d.hpp"
#include "runtime/device_profile.hpp"

namespace rayonet {

// The passes with a threshold of their own in the device profile: the forward (which a
// stride-1 data gradient runs too) and the weight gradient.
enum class WinogradPass { Forward, WeightGradient };

// Whether `pass` of a convolution of Cin input channels with kernels of kernel_size x
// kernel_size at `params` takes this path on a device of `profile`: a 3x3 kernel, stride 1,
// and at least the pass's threshold of input channels (profile.conv_winograd_min_channels or
// conv_winograd_weight_grad_min_channels; 0 turns the pass's path off).
bool winograd_applies(const DeviceProfile& profile, WinogradPass pass, std::int64_t cin, std::int64_t kernel_size,
                      const Conv2dParams& params);

// Whether a forward (or a stride-1 data gradient run as one) of x_shape's images at `params`
// takes this path when it transforms its kernels in the call: winograd_applies for
// WinogradPass::Forward, and at least profile.conv_winograd_min_tiles output tiles.
bool winograd_pays_per_call(const DeviceProfile& profile, std::int64_t cin, std::int64_t kernel_size,
                            const Shape& x_shape, const Conv2dParams& params);

// The 16 transformed kernels of a [Cout, Cin, 3, 3] weight, stored [Cout][16][Cin].
struct WinogradWeights {
  Tensor u;
  std::int64_t cout = 0, cin = 0;
};

// U of `weight` [Cout, Cin, 3, 3]; with `flip`, U of the weight's data-gradient form, each
// kernel turned by 180 degrees and Cin and Cout swapped (the result has Cout = weight's Cin).
// Throws Error when weight is not 3x3.
WinogradWeights winograd_weights(Context& ctx, const Tensor& weight, bool flip = false);

// y = conv(x, W) + bias, then the epilogue (conv2d.hpp), for the W that `u` came from; bias may
// be null. x is [N, u.cin, H, W]; y [N, u.cout, OH, OW] with OH = H + 2 * padding - 2. Throws
// Error on mismatched shapes or a stride other than 1, before anything is enqueued.
void winograd_forward(Context& ctx, const Tensor& x, const WinogradWeights& u, const Tensor* bias,
                      const Conv2dParams& params, Tensor& y, const Conv2dEpilogue& epilogue = {});

// dweight [Cout, Cin, 3, 3] = the gradient of that convolution's weight from x and dy, summed
// over the images in order: dU_e = dM_e x V_e^T over the tiles, dM = A dY A^T for each 2x2
// tile of dy, then dW = G^T dU G. Throws Error on mismatched shapes or a stride other than 1,
// before anything is enqueued.
void winograd_backward_weights(Context& ctx, const Tensor& x, const Tensor& dy, const Conv2dParams& params,
                               Tensor& dweight);

}  // namespace rayonet

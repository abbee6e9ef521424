// 3x3 stride-1 convolutions by Winograd's F(2x2, 3x3) (kernels/conv2d_winograd.cl): the input
// cut into 4x4 patches a 2x2 tile of output apart, each patch and each kernel transformed, 16
// GEMMs of depth Cin over the tiles (2.25x fewer multiply-adds than im2col's one of depth
// 9 Cin), and each 4x4 product transformed back into its 2x2 output pixels; the weight
// gradient by the same transforms. The forward also by F(4x4, 3x3)
// (kernels/conv2d_winograd4.cl): 6x6 patches 4 pixels apart, 36 GEMMs, 4x fewer multiply-adds.
// conv2d_forward, conv2d_backward_data and conv2d_backward_weights take these paths on their
// own where winograd_tile (winograd_applies for the weight gradient) says; inference, whose
// weights do not change, transforms them once (WinogradWeights) and calls winograd_forward
// itself. The results differ from the direct convolution's by rounding only (about 1e-6
// relative at the network's sizes with 2x2 tiles, 1e-5 with 4x4, whose transforms' entries
// run from 1/24 to 8), and are bitwise reproducible.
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

// What a Winograd product computes: a forward whose kernels are transformed once for many calls
// (inference: the weights do not change), a forward (or a stride-1 data gradient run as one)
// that transforms them in the call and pays for that itself (training), or a weight gradient.
enum class WinogradCall { ForwardTransformedOnce, ForwardTransformedPerCall, WeightGradient };

// The tile (output pixels a side) of `call` for a 3x3 stride-1 convolution of x_shape's images
// with Cin input channels at `params` on a device of `profile`; 0 for the column path
// (conv2d.hpp), and for every other convolution. 4, F(4x4, 3x3) (kernels/conv2d_winograd4.cl),
// from profile.conv_winograd4_min_channels input channels and conv_winograd4_min_tiles 4x4
// output tiles on (N ceil(OH / 4) ceil(OW / 4)); conv_winograd4_min_tiles_per_call for a
// forward that transforms its kernels and for a weight gradient, which write 36 Cout Cin floats
// of U or dU. Else 2, F(2x2, 3x3), where winograd_applies for the call's pass (and, for a
// forward that transforms its kernels, from profile.conv_winograd_min_tiles 2x2 tiles on).
int winograd_tile(const DeviceProfile& profile, std::int64_t cin, std::int64_t kernel_size, const Shape& x_shape,
                  const Conv2dParams& params, WinogradCall call);

// The transformed kernels of a [Cout, Cin, 3, 3] weight for F(tile x tile, 3x3), stored
// [Cout][(tile + 2)^2][Cin].
struct WinogradWeights {
  Tensor u;
  std::int64_t cout = 0, cin = 0;
  int tile = 2;
};

// U of `weight` [Cout, Cin, 3, 3] for output tiles of `tile` (2 or 4) pixels a side; with
// `flip`, U of the weight's data-gradient form, each kernel turned by 180 degrees and Cin and
// Cout swapped (the result has Cout = weight's Cin). Throws Error when weight is not 3x3 or the
// tile is neither 2 nor 4.
WinogradWeights winograd_weights(Context& ctx, const Tensor& weight, bool flip = false, int tile = 2);

// y = conv(x, W) + bias, then the epilogue (conv2d.hpp), for the W that `u` came from, by
// F(u.tile x u.tile, 3x3); bias may
// be null. x is [N, u.cin, H, W]; y [N, u.cout, OH, OW] with OH = H + 2 * padding - 2. Throws
// Error on mismatched shapes or a stride other than 1, before anything is enqueued.
void winograd_forward(Context& ctx, const Tensor& x, const WinogradWeights& u, const Tensor* bias,
                      const Conv2dParams& params, Tensor& y, const Conv2dEpilogue& epilogue = {});

// dweight [Cout, Cin, 3, 3] = the gradient of that convolution's weight from x and dy by
// F(tile x tile, 3x3) (tile 2 or 4), summed over the images in order: dU_e = dM_e x V_e^T over
// the tiles, dM = A dY A^T for each tile of dy, then dW = G^T dU G. Throws Error on mismatched
// shapes, a stride other than 1 or another tile, before anything is enqueued.
void winograd_backward_weights(Context& ctx, const Tensor& x, const Tensor& dy, const Conv2dParams& params,
                               Tensor& dweight, int tile = 2);

}  // namespace rayonet

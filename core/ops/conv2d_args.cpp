#include "core/ops/conv2d_args.hpp"

#include "core/ops/int_cast.hpp"

namespace rayonet {

namespace {

KernelArg int_arg(std::int64_t v) { return kernel_arg(to_int(v)); }

// C, H, W, pad, OH, OW: the first arguments of every column kernel but col2im.
std::vector<KernelArg> plane_args(const Conv2dPlane& p) {
  return {int_arg(p.channels), int_arg(p.height),     int_arg(p.width),
          int_arg(p.pad),      int_arg(p.out_height), int_arg(p.out_width)};
}

std::vector<KernelArg> with(std::vector<KernelArg> first, const std::vector<KernelArg>& rest) {
  first.insert(first.end(), rest.begin(), rest.end());
  return first;
}

}  // namespace

std::vector<KernelArg> Im2colPanelsArgs::list() const {
  return with(plane_args(plane), {int_arg(panel_width), int_arg(image_stride), kernel_arg(x), int_arg(x_off),
                                  kernel_arg(col), int_arg(col_off)});
}

std::vector<KernelArg> Im2colRowsArgs::list() const {
  return with(plane_args(plane), {kernel_arg(x), int_arg(x_off), kernel_arg(col), int_arg(col_off)});
}

std::vector<KernelArg> Im2colRowsPanelsArgs::list() const {
  return with(plane_args(plane), {kernel_arg(width_shift), kernel_arg(depth_shift), int_arg(padded_k), kernel_arg(x),
                                  int_arg(x_off), kernel_arg(col), int_arg(col_off)});
}

std::vector<KernelArg> Col2imArgs::list() const {
  return {int_arg(plane.height),     int_arg(plane.width),     int_arg(plane.pad),
          int_arg(plane.out_height), int_arg(plane.out_width), kernel_arg(col),
          int_arg(col_off),          kernel_arg(dx),           int_arg(dx_off)};
}

std::vector<KernelArg> Conv2dBiasFillArgs::list() const {
  return {int_arg(channels), int_arg(pixels), kernel_arg(bias), int_arg(bias_off), kernel_arg(y), int_arg(y_off)};
}

std::vector<KernelArg> Conv2dBiasGradArgs::list() const {
  return {int_arg(images), int_arg(channels), int_arg(pixels), kernel_arg(dy),
          int_arg(dy_off), kernel_arg(db),    int_arg(db_off)};
}

}  // namespace rayonet

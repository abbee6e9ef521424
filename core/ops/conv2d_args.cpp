#include "core/ops/conv2d_args.hpp"

#include "core/ops/kernel_args.hpp"

namespace rayonet {

namespace {

// C, H, W, pad, OH, OW: the first arguments of every column kernel but col2im.
KernelArgs plane_args(const Conv2dPlane& p) {
  KernelArgs args;
  args.arg(p.channels).arg(p.height).arg(p.width).arg(p.pad).arg(p.out_height).arg(p.out_width);
  return args;
}

}  // namespace

std::vector<KernelArg> Im2colPanelsArgs::list() const {
  return plane_args(plane).arg(panel_width).arg(image_stride).arg(x).arg(col).list();
}

std::vector<KernelArg> Im2colRowsArgs::list() const { return plane_args(plane).arg(x).arg(col).list(); }

std::vector<KernelArg> Im2colRowsPanelsArgs::list() const {
  return plane_args(plane).arg(width_shift).arg(depth_shift).arg(padded_k).arg(span).arg(x).arg(col).list();
}

std::vector<KernelArg> Col2imArgs::list() const {
  return KernelArgs()
      .arg(plane.height).arg(plane.width).arg(plane.pad).arg(plane.out_height).arg(plane.out_width)
      .arg(col).arg(dx).list();
}

std::vector<KernelArg> FlipWeightsArgs::list() const {
  return KernelArgs().arg(cout).arg(cin).arg(run).arg(weight).arg(flipped).list();
}

std::vector<KernelArg> Conv2dBiasFillArgs::list() const {
  return KernelArgs().arg(channels).arg(pixels).arg(bias).arg(residual).arg(y).list();
}

std::vector<KernelArg> Conv2dBiasGradArgs::list() const {
  return KernelArgs().arg(images).arg(channels).arg(pixels).arg(dy).arg(db).list();
}

std::vector<KernelArg> WinogradWeightsArgs::list() const {
  return KernelArgs().arg(cout).arg(cin).arg(flip).arg(weight).arg(u).arg(u_row).arg(streaming).list();
}

std::vector<KernelArg> WinogradInputArgs::list() const {
  return KernelArgs()
      .arg(channels).arg(height).arg(width).arg(pad).arg(tiles.tile_rows).arg(tiles.tile_cols).arg(tiles.tiles)
      .arg(panel_width).arg(e_stride).arg(x).arg(v).arg(streaming).list();
}

std::vector<KernelArg> WinogradOutputArgs::list() const {
  return KernelArgs()
      .arg(cout).arg(out_height).arg(out_width).arg(tiles.tile_rows).arg(tiles.tile_cols).arg(tiles.tiles)
      .arg(ldm).arg(e_stride).arg(m).arg(bias).arg(residual).arg(relu).arg(y).list();
}

std::vector<KernelArg> WinogradDyArgs::list() const {
  return KernelArgs()
      .arg(cout).arg(out_height).arg(out_width).arg(tiles.tile_rows).arg(tiles.tile_cols).arg(tiles.tiles)
      .arg(ldm).arg(e_stride).arg(dy).arg(m).arg(streaming).list();
}

std::vector<KernelArg> WinogradWeightsGradArgs::list() const {
  return KernelArgs().arg(cout).arg(cin).arg(e_stride).arg(du).arg(dw).list();
}

}  // namespace rayonet

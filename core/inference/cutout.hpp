// Cutting the object out of a photo before reconstruction: the network was trained on renders
// on white (SPEC 1), so a photo's background must become white. OpenCV's GrabCut separates
// the object, seeded either by a rectangle (the image minus a margin: the object is roughly
// centred and clear of the edges) or by the border (a thin frame is background, the rest
// unknown). Pixels it assigns to the background are set to white; then the object is framed
// as in the renders (centred, its box a set share of a square input).
#pragma once

#include "core/io/image.hpp"
#include "rayonet/reconstruct_options.hpp"

namespace rayonet {

// The pixels [x0, x1) x [y0, y1).
struct PixelBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// The share of the input's side that an object's bounding box fills (its longer side) in the
// renders the network learns from: the median over `rayonet synth --prepare` renders (96
// views of 16 objects, 137 px: median 0.83, 10% to 90% quantiles 0.63 to 0.99).
constexpr double kObjectShare = 0.83;

// Returns the image with the background white and, in object_box when given, the bounding
// box of the pixels kept. Cutout::None returns it unchanged (and leaves object_box alone).
// Error when GrabCut keeps nothing (no object found) or the image is too small to seed (< 8 px
// a side).
Image cut_out_object(const Image& image, Cutout mode, PixelBox* object_box = nullptr);

// A square image centred on `box` whose side is the box's longer side / share, white where it
// reaches past `image`: a cut-out object recentred and scaled as in the training renders.
// Error for an empty box or a share outside (0, 1].
Image frame_object(const Image& image, const PixelBox& box, double share = kObjectShare);

}  // namespace rayonet

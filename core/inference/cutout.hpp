// Cutting the object out of a photo before reconstruction: the network was trained on renders
// on white (SPEC 1), so a photo's background must become white. OpenCV's GrabCut separates
// the object, seeded either by a rectangle (the image minus a margin: the object is roughly
// centred and clear of the edges) or by the border (a thin frame is background, the rest
// unknown). Pixels it assigns to the background are set to white.
#pragma once

#include "core/io/image.hpp"
#include "rayonet/reconstruct_options.hpp"

namespace rayonet {

// Returns the image with the background white. Cutout::None returns it unchanged. Error when
// GrabCut keeps nothing (no object found) or the image is too small to seed (< 8 px a side).
Image cut_out_object(const Image& image, Cutout mode);

}  // namespace rayonet

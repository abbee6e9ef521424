// RGB images on the host: reading input photos/renders for the network (SPEC.md section 1:
// RGB in [0, 1], alpha composited onto white, resized to the encoder's input size) and writing
// renders and previews as PNG or JPEG. OpenCV does the decoding, encoding and resizing.
#pragma once

#include <string>
#include <vector>

namespace rayonet {

// Interleaved RGB floats in [0, 1], row-major: channel c of pixel (x, y) is
// rgb[3 * (y * width + x) + c].
struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;

  Image() = default;
  // A width x height image filled with `value` in every channel (default white).
  Image(int w, int h, float value = 1.0f);

  bool empty() const { return rgb.empty(); }
  float* pixel(int x, int y) { return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x); }
  const float* pixel(int x, int y) const { return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x); }
};

// Writes `image` as PNG (.png) or JPEG (.jpg, .jpeg; quality 95), chosen by the extension
// (any case). Values are clamped to [0, 1] and rounded to 8 bits, so an image whose values are
// k / 255 survives a PNG round trip exactly. The file is written atomically; any failure
// (unknown extension, empty image, unwritable folder) is an Error naming the path.
void write_image(const std::string& path, const Image& image);

// Reads a PNG or JPEG file (8- or 16-bit; grey, grey+alpha, RGB or RGBA; OpenCV decodes it) as
// RGB in [0, 1]; alpha is composited onto white (the alpha is the object's mask: the object on
// white, as in the renders the network learned from). A JPEG is turned upright by its EXIF
// orientation. A missing, unreadable or non-image file, another format, or a header declaring
// more than 2^25 pixels (checked before decoding) is an Error naming the path.
Image read_image(const std::string& path);
// The same, resized to size x size (the network input; aspect ratio is not kept, inputs are
// square renders). See resize_image.
Image read_image(const std::string& path, int size);

// Bilinear resize with pixel-centre alignment (PIL's and torchvision's convention) when
// enlarging, e.g. the 137 px renders to the encoder's 224; pixel-area averaging when shrinking,
// which, like PIL, does not alias. Sizes must be positive (Error otherwise).
Image resize_image(const Image& image, int width, int height);

// A non-square image centred in a square of its longer side, the margins filled with the
// background's colour (the per-channel median of the border pixels), so that resizing to the
// network's square input does not stretch the object. A square image is returned unchanged.
Image pad_to_square(const Image& image);

// The network's input layout: planar RGB [3, height, width], row-major, values unchanged
// (the ImageNet normalisation happens inside the encoder).
std::vector<float> to_planar_rgb(const Image& image);
// The inverse: planar [3, height, width] to an Image; Error unless the sizes are positive and
// planar holds 3 * width * height values.
Image from_planar_rgb(const std::vector<float>& planar, int width, int height);

}  // namespace rayonet

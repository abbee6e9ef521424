// Colour jitter, the training images' augmentation (torchvision's ColorJitter, in a fixed
// order): each image's brightness, contrast, saturation and hue are changed by factors drawn
// per image, so the encoder cannot key on the renders' exact colours and light. Training
// only; validation and inference see the images as they are.
#pragma once

#include <random>
#include <vector>

namespace rayonet::data {

// The strengths: brightness, contrast and saturation factors are drawn from [1 - x, 1 + x]
// (brightness at least 0), the hue shift from [-hue, hue] turns of the colour circle. All 0:
// off, and the images are not touched.
struct ColorJitter {
  float brightness = 0, contrast = 0, saturation = 0, hue = 0;

  bool enabled() const { return brightness > 0 || contrast > 0 || saturation > 0 || hue > 0; }
  void validate() const;  // Error unless brightness, contrast, saturation in [0, 1], hue in [0, 0.5]
};

// One image's draw.
struct JitterFactors {
  float brightness = 1, contrast = 1, saturation = 1, hue = 0;
};

// Draws brightness, contrast, saturation, hue in that order (4 draws whatever the strengths, so
// one strength set to 0 does not shift the others' draws).
JitterFactors draw_jitter_factors(const ColorJitter& jitter, std::mt19937_64& rng);

// planar: [3, pixels] RGB in [0, 1], changed in place, each step clamped to [0, 1]:
//   brightness  x <- b x
//   contrast    x <- c x + (1 - c) mean(luma)        luma = 0.299 R + 0.587 G + 0.114 B
//   saturation  x <- s x + (1 - s) luma(pixel)
//   hue         RGB rotated by 2 pi h about the grey axis (1, 1, 1) (a linear stand-in for HSV's
//               hue shift: greys stay grey; a third of a turn takes red to green)
void apply_color_jitter(std::vector<float>& planar, const JitterFactors& factors);

}  // namespace rayonet::data

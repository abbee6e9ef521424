// GrabCut cut-out on a synthetic "photo": a textured object on a cluttered, coloured background.
#include <algorithm>
#include <cmath>

#include "core/inference/cutout.hpp"
#include "runtime/error.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

// A reddish ellipse with stripes, centred, on a noisy blue-green gradient.
Image photo(int w, int h, bool (*inside)(double, double)) {
  Image im(w, h);
  const auto noise = testing::random_vector(static_cast<std::size_t>(w) * h * 3, 77, -0.08f, 0.08f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      float* p = im.pixel(x, y);
      const double u = (x + 0.5) / w, v = (y + 0.5) / h;
      const float* n = &noise[3 * (static_cast<std::size_t>(y) * w + x)];
      if (inside(u, v)) {
        const float stripe = (x / 6) % 2 ? 0.15f : 0.0f;
        p[0] = 0.8f + n[0] - stripe, p[1] = 0.25f + n[1], p[2] = 0.2f + n[2];
      } else {
        p[0] = 0.1f + n[0], p[1] = static_cast<float>(0.4 + 0.3 * u) + n[1], p[2] = static_cast<float>(0.5 + 0.3 * v) + n[2];
      }
    }
  return im;
}

bool ellipse(double u, double v) { return std::pow((u - 0.5) / 0.3, 2) + std::pow((v - 0.52) / 0.35, 2) < 1; }

bool is_white(const float* p) { return p[0] == 1.0f && p[1] == 1.0f && p[2] == 1.0f; }

}  // namespace

class CutoutTest : public ::testing::TestWithParam<Cutout> {};

TEST_P(CutoutTest, KeepsTheObjectAndWhitensTheBackground) {
  const int w = 150, h = 130;
  const Image in = photo(w, h, ellipse);
  const Image out = cut_out_object(in, GetParam());
  int object = 0, object_kept = 0, background = 0, background_white = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool obj = ellipse((x + 0.5) / w, (y + 0.5) / h);
      const bool white = is_white(out.pixel(x, y));
      if (obj) {
        ++object;
        if (!white) {
          ++object_kept;
          for (int c = 0; c < 3; ++c) ASSERT_EQ(out.pixel(x, y)[c], in.pixel(x, y)[c]) << "kept pixels are unchanged";
        }
      } else {
        ++background;
        background_white += white;
      }
    }
  EXPECT_GT(object_kept, 0.97 * object) << object_kept << " of " << object << " object pixels kept";
  EXPECT_GT(background_white, 0.97 * background) << background_white << " of " << background << " background pixels whitened";
}

TEST_P(CutoutTest, BoxesTheObject) {
  const int w = 150, h = 130;
  PixelBox box;
  cut_out_object(photo(w, h, ellipse), GetParam(), &box);
  // The ellipse spans u in 0.2 .. 0.8 and v in 0.17 .. 0.87.
  EXPECT_NEAR(box.x0, 0.2 * w, 3);
  EXPECT_NEAR(box.x1, 0.8 * w, 3);
  EXPECT_NEAR(box.y0, 0.17 * h, 3);
  EXPECT_NEAR(box.y1, 0.87 * h, 3);
}

INSTANTIATE_TEST_SUITE_P(Seeds, CutoutTest, ::testing::Values(Cutout::Rect, Cutout::Border),
                         [](const auto& param_info) { return param_info.param == Cutout::Rect ? "Rect" : "Border"; });

TEST(Cutout, NoneIsTheIdentityAndTinyImagesAreErrors) {
  const Image in = photo(40, 30, ellipse);
  EXPECT_EQ(cut_out_object(in, Cutout::None).rgb, in.rgb);
  EXPECT_THROW(cut_out_object(Image(5, 40), Cutout::Rect), Error);
}

TEST(Cutout, FrameCentresTheBoxAtItsShareOfASquare) {
  // A black 20 x 30 object at (10, 20) near the left edge of a white 100 x 60 image.
  Image in(100, 60);
  for (int y = 20; y < 50; ++y)
    for (int x = 10; x < 30; ++x) std::fill_n(in.pixel(x, y), 3, 0.0f);
  for (const double share : {0.5, kObjectShare, 1.0}) {
    const Image out = frame_object(in, {10, 20, 30, 50}, share);
    const int side = static_cast<int>(std::lround(30 / share));
    ASSERT_EQ(out.width, side) << share;
    ASSERT_EQ(out.height, side) << share;
    PixelBox dark{side, side, 0, 0};
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x)
        if (!is_white(out.pixel(x, y)))
          dark = {std::min(dark.x0, x), std::min(dark.y0, y), std::max(dark.x1, x + 1), std::max(dark.y1, y + 1)};
    EXPECT_EQ(dark.x1 - dark.x0, 20) << share;
    EXPECT_EQ(dark.y1 - dark.y0, 30) << share;  // the longer side: share of the square
    EXPECT_NEAR(dark.x0 + dark.x1, side, 1) << share;  // centred
    EXPECT_NEAR(dark.y0 + dark.y1, side, 1) << share;
  }
  EXPECT_THROW(frame_object(in, {5, 5, 5, 9}), Error);
  EXPECT_THROW(frame_object(in, {10, 20, 30, 50}, 0.0), Error);
}

}  // namespace rayonet

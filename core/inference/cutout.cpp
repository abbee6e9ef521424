#include "core/inference/cutout.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "runtime/error.hpp"

namespace rayonet {

namespace {

constexpr double kMargin = 0.05;  // of each side: the rectangle seed's inset, the border seed's frame
constexpr int kIterations = 5;

}  // namespace

Image cut_out_object(const Image& image, Cutout mode, PixelBox* object_box) {
  if (mode == Cutout::None) return image;
  if (image.width < 8 || image.height < 8)
    throw Error("cutout: the image is " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                ", too small for GrabCut (8x8 at least)");
  cv::Mat bgr(image.height, image.width, CV_8UC3);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const float* p = image.pixel(x, y);
      for (int c = 0; c < 3; ++c)
        bgr.at<cv::Vec3b>(y, x)[2 - c] = static_cast<unsigned char>(std::lround(std::clamp(p[c], 0.0f, 1.0f) * 255));
    }
  const int mx = std::max(1, static_cast<int>(kMargin * image.width)), my = std::max(1, static_cast<int>(kMargin * image.height));
  cv::Mat mask(image.height, image.width, CV_8UC1, cv::Scalar(cv::GC_BGD)), bg_model, fg_model;
  const cv::Rect inner(mx, my, image.width - 2 * mx, image.height - 2 * my);
  if (mode == Cutout::Rect) {
    cv::grabCut(bgr, mask, inner, bg_model, fg_model, kIterations, cv::GC_INIT_WITH_RECT);
  } else {
    mask(inner).setTo(cv::Scalar(cv::GC_PR_FGD));
    cv::grabCut(bgr, mask, cv::Rect(), bg_model, fg_model, kIterations, cv::GC_INIT_WITH_MASK);
  }
  Image out = image;
  int kept = 0;
  PixelBox box{image.width, image.height, 0, 0};
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const unsigned char m = mask.at<unsigned char>(y, x);
      if (m == cv::GC_FGD || m == cv::GC_PR_FGD) {
        ++kept;
        box = {std::min(box.x0, x), std::min(box.y0, y), std::max(box.x1, x + 1), std::max(box.y1, y + 1)};
      } else {
        float* p = out.pixel(x, y);
        p[0] = p[1] = p[2] = 1.0f;
      }
    }
  if (kept == 0) throw Error("cutout: GrabCut found no object in the image");
  if (object_box) *object_box = box;
  return out;
}

Image frame_object(const Image& image, const PixelBox& box, double share) {
  const int w = box.x1 - box.x0, h = box.y1 - box.y0;
  if (w <= 0 || h <= 0) throw Error("frame_object: the object's box is empty");
  if (!(share > 0 && share <= 1)) throw Error("frame_object: share " + std::to_string(share) + " is not in (0, 1]");
  const int side = std::max(std::max(w, h), static_cast<int>(std::lround(std::max(w, h) / share)));
  const int left = static_cast<int>(std::lround((box.x0 + box.x1 - side) / 2.0));
  const int top = static_cast<int>(std::lround((box.y0 + box.y1 - side) / 2.0));
  Image out(side, side);
  for (int y = std::max(0, top); y < std::min(image.height, top + side); ++y)
    for (int x = std::max(0, left); x < std::min(image.width, left + side); ++x)
      std::copy_n(image.pixel(x, y), 3, out.pixel(x - left, y - top));
  return out;
}

}  // namespace rayonet

#include "core/io/image.hpp"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <utility>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/io/atomic_file.hpp"
#include "runtime/error.hpp"

namespace rayonet {

Image::Image(int w, int h, float value) : width(w), height(h), rgb(3 * static_cast<std::size_t>(w) * h, value) {}

namespace {

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

void check_size(const Image& image, const std::string& what) {
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != 3 * static_cast<std::size_t>(image.width) * image.height)
    throw Error(what + ": image is empty or its pixel count does not match " + std::to_string(image.width) + " x " +
                std::to_string(image.height));
}

// A CV_32FC3 view (no copy) of the image's RGB floats.
cv::Mat as_mat(const Image& image) {
  return cv::Mat(image.height, image.width, CV_32FC3, const_cast<float*>(image.rgb.data()));
}

// The most pixels read_image decodes: 33.5 million (a 6000 x 5000 photo fits), about 1.3 GB at
// the peak of decoding and converting to floats. OpenCV's own limit (2^30 pixels) would let a
// few hostile header bytes allocate 4 GB for the decoded pixels and 16 GB for the floats.
constexpr std::uint64_t kMaxPixels = std::uint64_t{1} << 25;

std::uint64_t big_endian(const unsigned char* bytes, int count) {
  std::uint64_t v = 0;
  for (int i = 0; i < count; ++i) v = v << 8 | bytes[i];
  return v;
}

// The width and height that a PNG (its IHDR chunk) or a JPEG (its frame header, SOFn, found by
// walking the markers before it as libjpeg does) declares, read before OpenCV allocates
// anything; Error for other files and for headers that end before saying.
std::pair<std::uint64_t, std::uint64_t> declared_size(const std::vector<char>& file, const std::string& path) {
  const auto* b = reinterpret_cast<const unsigned char*>(file.data());
  const std::size_t n = file.size();
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (n >= 8 && std::memcmp(b, kPng, 8) == 0) {
    if (n < 24 || std::memcmp(b + 12, "IHDR", 4) != 0)
      throw Error("'" + path + "' is not a readable image (a PNG without its IHDR header)");
    return {big_endian(b + 16, 4), big_endian(b + 20, 4)};
  }
  if (n >= 2 && b[0] == 0xff && b[1] == 0xd8) {
    std::size_t i = 2;
    for (;;) {
      while (i < n && b[i] != 0xff) ++i;  // bytes between markers are skipped, as libjpeg does
      while (i < n && b[i] == 0xff) ++i;  // fill bytes
      if (i >= n) break;
      const unsigned char marker = b[i++];
      if (marker == 0x01 || marker == 0xd8 || (marker >= 0xd0 && marker <= 0xd7)) continue;  // no length field
      if (marker == 0xd9 || marker == 0xda) break;  // end of image or start of scan: no frame header came
      const bool frame = marker >= 0xc0 && marker <= 0xcf && marker != 0xc4 && marker != 0xc8 && marker != 0xcc;
      if (frame) {  // length (2 bytes), precision (1), height (2), width (2)
        if (i + 7 > n) break;
        return {big_endian(b + i + 5, 2), big_endian(b + i + 3, 2)};
      }
      if (i + 2 > n) break;
      i += big_endian(b + i, 2);
    }
    throw Error("'" + path + "' is not a readable image (a JPEG without a frame header before its data)");
  }
  throw Error("'" + path + "' is not a readable image (rayonet reads PNG and JPEG files)");
}

Image from_mat(const cv::Mat& rgb32) {
  Image out(rgb32.cols, rgb32.rows);
  cv::Mat view(out.height, out.width, CV_32FC3, out.rgb.data());
  rgb32.copyTo(view);
  return out;
}

}  // namespace

void write_image(const std::string& path, const Image& image) {
  check_size(image, "cannot write '" + path + "'");
  const std::string ext = lower_extension(path);
  std::vector<int> params;
  if (ext == ".jpg" || ext == ".jpeg")
    params = {cv::IMWRITE_JPEG_QUALITY, 95};
  else if (ext != ".png")
    throw Error("cannot write '" + path + "': unknown image format '" + ext + "' (use .png, .jpg or .jpeg)");

  // convertTo rounds to nearest and saturates, i.e. round(clamp(v, 0, 1) * 255).
  cv::Mat bgr8;
  cv::Mat bgr;
  cv::cvtColor(as_mat(image), bgr, cv::COLOR_RGB2BGR);
  bgr.convertTo(bgr8, CV_8UC3, 255.0);
  std::vector<unsigned char> bytes;
  try {
    if (!cv::imencode(ext, bgr8, bytes, params)) throw Error("cannot write '" + path + "': encoding failed");
  } catch (const cv::Exception& e) {
    throw Error("cannot write '" + path + "': " + e.what());
  }
  write_file_atomically(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  });
}

Image read_image(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in || std::filesystem::is_directory(path)) throw Error("cannot open image '" + path + "'");
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto [width, height] = declared_size(bytes, path);
  if (width > kMaxPixels || height > kMaxPixels || width * height > kMaxPixels)
    throw Error("'" + path + "': its header declares " + std::to_string(width) + " x " + std::to_string(height) +
                " pixels, more than the " + std::to_string(kMaxPixels) + " rayonet reads");
  // OpenCV applies a JPEG's EXIF orientation (how a camera says it was held) only when it
  // converts (IMREAD_COLOR), never with IMREAD_UNCHANGED; JPEGs have no alpha to keep, so they
  // are converted and PNGs keep their channels and depth.
  const bool jpeg = static_cast<unsigned char>(bytes[0]) == 0xFF && static_cast<unsigned char>(bytes[1]) == 0xD8;
  cv::Mat raw;
  try {
    // A 1-row Mat over the bytes; imdecode returns an empty Mat for anything it cannot decode.
    raw = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data())),
                       jpeg ? cv::IMREAD_COLOR : cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw Error("'" + path + "' is not a readable image: " + e.what());
  }
  if (raw.empty()) throw Error("'" + path + "' is not a readable image (corrupt, truncated or not an image file)");

  float full_scale;
  if (raw.depth() == CV_8U)
    full_scale = 255.0f;
  else if (raw.depth() == CV_16U)
    full_scale = 65535.0f;
  else
    throw Error("'" + path + "': unsupported pixel type (only 8- and 16-bit images are read)");
  // Divide rather than let convertTo multiply by 1 / 255: k / 255.0f is the float nearest to
  // k / 255, so 8-bit values written by write_image read back bit for bit.
  cv::Mat f;
  raw.convertTo(f, CV_MAKETYPE(CV_32F, raw.channels()));
  float* values = f.ptr<float>();  // convertTo's output is continuous
  for (std::size_t i = 0; i < f.total() * f.channels(); ++i) values[i] /= full_scale;

  cv::Mat rgb, alpha;
  switch (f.channels()) {
    case 1: cv::cvtColor(f, rgb, cv::COLOR_GRAY2RGB); break;
    case 2: {
      std::vector<cv::Mat> planes;
      cv::split(f, planes);
      cv::cvtColor(planes[0], rgb, cv::COLOR_GRAY2RGB);
      alpha = planes[1];
      break;
    }
    case 3: cv::cvtColor(f, rgb, cv::COLOR_BGR2RGB); break;
    case 4: {
      cv::cvtColor(f, rgb, cv::COLOR_BGRA2RGB);
      cv::extractChannel(f, alpha, 3);
      break;
    }
    default: throw Error("'" + path + "': unsupported channel count " + std::to_string(f.channels()));
  }
  if (!alpha.empty()) {
    // Composite onto white: c * a + (1 - a), exactly c where a = 1 and 1 where a = 0 (OpenCV's
    // matrix expressions are off by an ulp there).
    for (int y = 0; y < rgb.rows; ++y)
      for (int x = 0; x < rgb.cols; ++x) {
        const float a = alpha.at<float>(y, x);
        cv::Vec3f& c = rgb.at<cv::Vec3f>(y, x);
        for (int k = 0; k < 3; ++k) c[k] = c[k] * a + (1.0f - a);
      }
  }
  return from_mat(rgb);
}

Image read_image(const std::string& path, int size) {
  if (size <= 0) throw Error("reading '" + path + "': resize target " + std::to_string(size) + " must be positive");
  const Image image = read_image(path);
  return resize_image(image, size, size);
}

Image resize_image(const Image& image, int width, int height) {
  check_size(image, "resize_image");
  if (width <= 0 || height <= 0)
    throw Error("resize_image: target size " + std::to_string(width) + " x " + std::to_string(height) +
                " must be positive");
  if (width == image.width && height == image.height) return image;
  const bool shrinking = width < image.width || height < image.height;
  cv::Mat out;
  cv::resize(as_mat(image), out, cv::Size(width, height), 0, 0, shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
  return from_mat(out);
}

Image pad_to_square(const Image& image) {
  check_size(image, "pad_to_square");
  if (image.width == image.height) return image;
  // The background's colour: per channel, the median of the border pixels.
  std::vector<float> border[3];
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (x == 0 || y == 0 || x == image.width - 1 || y == image.height - 1)
        for (int c = 0; c < 3; ++c) border[c].push_back(image.pixel(x, y)[c]);
  cv::Scalar colour;
  for (int c = 0; c < 3; ++c) {
    std::nth_element(border[c].begin(), border[c].begin() + border[c].size() / 2, border[c].end());
    colour[c] = border[c][border[c].size() / 2];
  }
  const int side = std::max(image.width, image.height);
  const int left = (side - image.width) / 2, top = (side - image.height) / 2;
  cv::Mat out;
  cv::copyMakeBorder(as_mat(image), out, top, side - image.height - top, left, side - image.width - left,
                     cv::BORDER_CONSTANT, colour);
  return from_mat(out);
}

std::vector<float> to_planar_rgb(const Image& image) {
  check_size(image, "to_planar_rgb");
  const std::size_t n = static_cast<std::size_t>(image.width) * image.height;
  std::vector<float> planar(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t c = 0; c < 3; ++c) planar[c * n + i] = image.rgb[3 * i + c];
  return planar;
}

Image from_planar_rgb(const std::vector<float>& planar, int width, int height) {
  if (width <= 0 || height <= 0 || planar.size() != 3 * static_cast<std::size_t>(width) * height)
    throw Error("from_planar_rgb: " + std::to_string(planar.size()) + " values are not a planar RGB image of " +
                std::to_string(width) + " x " + std::to_string(height));
  Image image(width, height);
  const std::size_t n = static_cast<std::size_t>(width) * height;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t c = 0; c < 3; ++c) image.rgb[3 * i + c] = planar[c * n + i];
  return image;
}

}  // namespace rayonet

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/io/image.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace fs = std::filesystem;

class ImageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rayonet-img-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // Every channel value a multiple of 1/255, different per pixel and channel.
  static Image pattern(int w, int h) {
    Image im(w, h);
    for (std::size_t i = 0; i < im.rgb.size(); ++i) im.rgb[i] = static_cast<float>((i * 37 + 11) % 256) / 255.0f;
    return im;
  }

  void write_text(const std::string& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

  // Expects read_image(p) to throw an Error whose message names p.
  static void expect_named_error(const std::string& p) {
    try {
      read_image(p);
      ADD_FAILURE() << "no error for " << p;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  }

  fs::path dir_;
};

TEST_F(ImageTest, PngRoundTripIsExactFor8BitValues) {
  const Image im = pattern(7, 5);
  write_image(path("a.png"), im);
  const Image back = read_image(path("a.png"));
  EXPECT_EQ(back.width, 7);
  EXPECT_EQ(back.height, 5);
  EXPECT_EQ(back.rgb, im.rgb);
  // Channel order on disk is what other readers expect: OpenCV's BGR of our RGB.
  const cv::Mat bgr = cv::imread(path("a.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0)[2], static_cast<int>(std::lround(im.rgb[0] * 255)));
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0)[0], static_cast<int>(std::lround(im.rgb[2] * 255)));
}

TEST_F(ImageTest, WritingClampsAndRoundsAndJpegIsClose) {
  Image im(4, 4, 0.5f);
  im.rgb[0] = -0.3f;
  im.rgb[1] = 1.7f;
  im.rgb[2] = 0.5f / 255.0f + 0.01f / 255.0f;  // rounds up to 1/255
  write_image(path("c.PNG"), im);
  const Image back = read_image(path("c.PNG"));
  EXPECT_EQ(back.rgb[0], 0.0f);
  EXPECT_EQ(back.rgb[1], 1.0f);
  EXPECT_EQ(back.rgb[2], 1.0f / 255.0f);
  EXPECT_EQ(back.rgb[3], 128.0f / 255.0f);

  const Image smooth = Image(16, 16, 0.25f);
  write_image(path("s.jpg"), smooth);
  const Image jpeg = read_image(path("s.jpg"));
  ASSERT_EQ(jpeg.rgb.size(), smooth.rgb.size());
  for (std::size_t i = 0; i < jpeg.rgb.size(); ++i) ASSERT_NEAR(jpeg.rgb[i], 0.25f, 0.02f);
}

TEST_F(ImageTest, WriteReplacesAtomicallyAndRejectsBadTargets) {
  write_image(path("a.png"), pattern(3, 3));
  write_image(path("a.png"), Image(2, 2, 0.0f));
  EXPECT_EQ(read_image(path("a.png")).width, 2);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator{}), 1);  // no temp files left
  EXPECT_THROW(write_image(path("a.bmp"), pattern(3, 3)), Error);
  EXPECT_THROW(write_image(path("no/such/folder/a.png"), pattern(3, 3)), Error);
  EXPECT_THROW(write_image(path("e.png"), Image{}), Error);
}

TEST_F(ImageTest, AlphaIsCompositedOntoWhiteAndGreyIsReplicated) {
  // 2 x 1 RGBA: opaque red, and pure blue at alpha 0.25 (64 / 255).
  cv::Mat bgra(1, 2, CV_8UC4);
  bgra.at<cv::Vec4b>(0, 0) = {0, 0, 255, 255};
  bgra.at<cv::Vec4b>(0, 1) = {255, 0, 0, 64};
  ASSERT_TRUE(cv::imwrite(path("rgba.png"), bgra));
  const Image im = read_image(path("rgba.png"));
  const float a = 64.0f / 255.0f;
  EXPECT_FLOAT_EQ(im.pixel(0, 0)[0], 1.0f);
  EXPECT_FLOAT_EQ(im.pixel(0, 0)[1], 0.0f);
  EXPECT_FLOAT_EQ(im.pixel(1, 0)[0], 1.0f - a);
  EXPECT_FLOAT_EQ(im.pixel(1, 0)[1], 1.0f - a);
  EXPECT_FLOAT_EQ(im.pixel(1, 0)[2], 1.0f);

  cv::Mat grey(1, 1, CV_16UC1, cv::Scalar(65535 / 5));  // 16-bit grey: 0.2
  ASSERT_TRUE(cv::imwrite(path("grey16.png"), grey));
  const Image g = read_image(path("grey16.png"));
  for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(g.rgb[c], 0.2f);
}

namespace {

// A real JPEG file as a camera writes it: an EXIF APP1 segment right after the start of
// image, holding one IFD entry, Orientation (0x0112, SHORT) = `orientation`.
std::string jpeg_with_orientation(const cv::Mat& bgr, int orientation) {
  std::vector<unsigned char> jpeg;
  EXPECT_TRUE(cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95}));
  const unsigned char exif[] = {0xFF, 0xE1, 0x00, 34, 'E', 'x', 'i', 'f', 0, 0,
                                'I', 'I', 42, 0, 8, 0, 0, 0,  // TIFF header, little-endian, IFD at 8
                                1, 0,                         // one entry
                                0x12, 0x01, 3, 0, 1, 0, 0, 0, static_cast<unsigned char>(orientation), 0, 0, 0,
                                0, 0, 0, 0};  // no next IFD
  std::string bytes(jpeg.begin(), jpeg.begin() + 2);
  bytes.append(reinterpret_cast<const char*>(exif), sizeof exif);
  bytes.append(jpeg.begin() + 2, jpeg.end());
  return bytes;
}

}  // namespace

TEST_F(ImageTest, JpegIsTurnedUprightByItsExifOrientation) {
  // Stored 64 x 48: the top-left quadrant red, the rest blue.
  cv::Mat bgr(48, 64, CV_8UC3, cv::Scalar(255, 0, 0));
  bgr(cv::Rect(0, 0, 32, 24)).setTo(cv::Scalar(0, 0, 255));
  struct Case {
    int orientation, width, height;
    int red_x, red_y;  // the quadrant where the red one is shown: 0 left/top, 1 right/bottom
  };
  // 1: as stored; 3: turned 180 degrees; 6: 90 degrees clockwise; 8: 90 degrees anticlockwise.
  for (const Case& c : {Case{1, 64, 48, 0, 0}, Case{3, 64, 48, 1, 1}, Case{6, 48, 64, 1, 0}, Case{8, 48, 64, 0, 1}}) {
    const std::string file = path("photo-" + std::to_string(c.orientation) + ".jpg");
    write_text(file, jpeg_with_orientation(bgr, c.orientation));
    const Image im = read_image(file);
    ASSERT_EQ(im.width, c.width) << "orientation " << c.orientation;
    ASSERT_EQ(im.height, c.height) << "orientation " << c.orientation;
    for (int qy = 0; qy < 2; ++qy)
      for (int qx = 0; qx < 2; ++qx) {
        const float* p = im.pixel((2 * qx + 1) * im.width / 4, (2 * qy + 1) * im.height / 4);
        const bool red = qx == c.red_x && qy == c.red_y;
        EXPECT_NEAR(p[0], red ? 1.0f : 0.0f, 0.1f) << "orientation " << c.orientation << " quadrant " << qx << qy;
        EXPECT_NEAR(p[2], red ? 0.0f : 1.0f, 0.1f) << "orientation " << c.orientation << " quadrant " << qx << qy;
      }
  }
}

TEST_F(ImageTest, PadToSquareCentresOnTheBorderColour) {
  // A wide grey image (0.6) with a dark object in the middle: padded above and below with grey.
  Image wide(40, 20, 0.6f);
  for (int y = 5; y < 15; ++y)
    for (int x = 15; x < 25; ++x) wide.pixel(x, y)[1] = 0.1f;
  const Image sq = pad_to_square(wide);
  ASSERT_EQ(sq.width, 40);
  ASSERT_EQ(sq.height, 40);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) {
      const bool inside = y >= 10 && y < 30;
      const float* expected = inside ? wide.pixel(x, y - 10) : nullptr;
      for (int c = 0; c < 3; ++c)
        ASSERT_EQ(sq.pixel(x, y)[c], inside ? expected[c] : 0.6f) << x << ", " << y << " channel " << c;
    }
  // Tall: padded left and right; square: unchanged.
  const Image tall = pad_to_square(Image(7, 10, 0.3f));
  EXPECT_EQ(tall.width, 10);
  EXPECT_EQ(tall.rgb, Image(10, 10, 0.3f).rgb);
  const Image square = pattern(9, 9);
  EXPECT_EQ(pad_to_square(square).rgb, square.rgb);
}

TEST_F(ImageTest, UnreadableFilesAreErrorsNamingTheFile) {
  expect_named_error(path("missing.png"));
  write_text(path("notes.png"), "this is a text file, not a picture\n");
  expect_named_error(path("notes.png"));
  write_text(path("empty.jpg"), "");
  expect_named_error(path("empty.jpg"));
  expect_named_error(dir_.string());  // a folder
  // A real PNG cut short: the header survives, the pixel data does not.
  write_image(path("whole.png"), pattern(64, 64));
  std::ifstream in(path("whole.png"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  write_text(path("cut.png"), bytes.substr(0, bytes.size() / 3));
  expect_named_error(path("cut.png"));
}

// The size a PNG or JPEG header declares is checked before OpenCV allocates the image: a few
// bytes claiming 100000 x 100000 pixels are refused by name, as is any other format.
TEST_F(ImageTest, DeclaredSizeIsCheckedBeforeDecoding) {
  const auto read_bytes = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  const auto expect_refused = [](const std::string& p, const std::string& why) {
    try {
      read_image(p);
      ADD_FAILURE() << "no error for " << p;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  write_image(path("small.png"), pattern(8, 8));
  std::string png = read_bytes(path("small.png"));
  png.replace(16, 8, std::string("\x00\x01\x86\xa0\x00\x01\x86\xa0", 8));  // IHDR width, height: 100000
  write_text(path("huge.png"), png);
  expect_refused(path("huge.png"), "its header declares 100000 x 100000 pixels");

  write_image(path("small.jpg"), pattern(8, 8));
  std::string jpeg = read_bytes(path("small.jpg"));
  const std::size_t frame = jpeg.find("\xff\xc0");  // baseline frame header: length, precision, height, width
  ASSERT_NE(frame, std::string::npos);
  jpeg.replace(frame + 5, 4, std::string("\x9c\x40\x9c\x40", 4));  // 40000 x 40000
  write_text(path("huge.jpg"), jpeg);
  expect_refused(path("huge.jpg"), "its header declares 40000 x 40000 pixels");

  std::vector<unsigned char> bmp;
  ASSERT_TRUE(cv::imencode(".bmp", cv::Mat(4, 4, CV_8UC3, cv::Scalar(1, 2, 3)), bmp));
  write_text(path("small.bmp"), std::string(bmp.begin(), bmp.end()));
  expect_refused(path("small.bmp"), "rayonet reads PNG and JPEG files");
}

TEST_F(ImageTest, ResizeChecksSizesAndKeepsConstantsConstant) {
  write_image(path("a.png"), Image(137, 137, 0.4f));
  const Image big = read_image(path("a.png"), 224);
  EXPECT_EQ(big.width, 224);
  EXPECT_EQ(big.height, 224);
  for (float v : big.rgb) ASSERT_NEAR(v, 102.0f / 255.0f, 1e-6);
  EXPECT_THROW(read_image(path("a.png"), 0), Error);
  EXPECT_THROW(resize_image(big, -1, 5), Error);
  EXPECT_THROW(resize_image(Image{}, 5, 5), Error);

  const Image small = resize_image(pattern(8, 6), 4, 3);
  EXPECT_EQ(small.width, 4);
  EXPECT_EQ(small.height, 3);
  EXPECT_EQ(small.rgb.size(), 36u);
  // Enlarging is bilinear with pixel-centre alignment (clamped at the border): a 2 x 1 ramp
  // 0 -> 1 at 4 x 1 samples the source at x = -0.25, 0.25, 0.75, 1.25.
  Image ramp(2, 1, 0.0f);
  for (int c = 0; c < 3; ++c) ramp.pixel(1, 0)[c] = 1.0f;
  const Image wide = resize_image(ramp, 4, 1);
  const float expected[] = {0.0f, 0.25f, 0.75f, 1.0f};
  for (int x = 0; x < 4; ++x) EXPECT_NEAR(wide.pixel(x, 0)[0], expected[x], 1e-6) << x;
}

TEST_F(ImageTest, PlanarLayoutIsChannelThenRowThenColumnAndConvertsBack) {
  const Image im = pattern(3, 2);
  const std::vector<float> p = to_planar_rgb(im);
  ASSERT_EQ(p.size(), 18u);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 3; ++x) EXPECT_EQ(p[(c * 2 + y) * 3 + x], im.pixel(x, y)[c]);
  const Image back = from_planar_rgb(p, 3, 2);
  EXPECT_EQ(back.width, 3);
  EXPECT_EQ(back.height, 2);
  EXPECT_EQ(back.rgb, im.rgb);
  EXPECT_THROW(from_planar_rgb(p, 2, 4), Error);
  EXPECT_THROW(from_planar_rgb({}, 0, 0), Error);
}

}  // namespace rayonet

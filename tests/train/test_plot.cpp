// The training curves PNG: drawn from log records, readable, with each series visible.
#include <cmath>
#include <filesystem>

#include "core/io/image.hpp"
#include "core/train/plot.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

// Pixels close to colour (r, g, b) in [0, 1].
int count_colour(const Image& im, float r, float g, float b) {
  int n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const float* p = im.pixel(x, y);
      n += std::abs(p[0] - r) < 0.05f && std::abs(p[1] - g) < 0.05f && std::abs(p[2] - b) < 0.05f;
    }
  return n;
}

}  // namespace

TEST(TrainingCurves, DrawsLossAndIouSeries) {
  std::vector<nlohmann::json> records;
  for (int step = 10; step <= 500; step += 10) records.push_back({{"step", step}, {"loss", 50.0 / step + 2}});
  for (int step = 100; step <= 500; step += 100)
    records.push_back({{"step", step}, {"val_loss", 3.0 - step / 1000.0}, {"val_iou", step / 1000.0}});
  records.push_back({{"step", 510}, {"event", "non-finite"}});  // records without values are skipped
  const std::string path = (std::filesystem::temp_directory_path() / "rayonet-curves-test.png").string();
  plot_training_curves(records, path);
  const Image im = read_image(path);
  EXPECT_EQ(im.width, 1000);
  EXPECT_EQ(im.height, 360);
  // The series colours (OpenCV BGR scalars in plot.cpp): train loss, val loss, val IoU.
  EXPECT_GT(count_colour(im, 30 / 255.0f, 100 / 255.0f, 200 / 255.0f), 100) << "train loss line";
  EXPECT_GT(count_colour(im, 220 / 255.0f, 30 / 255.0f, 30 / 255.0f), 100) << "val loss line";
  EXPECT_GT(count_colour(im, 40 / 255.0f, 160 / 255.0f, 40 / 255.0f), 100) << "val IoU line";

  // An empty log still gives a picture (panels saying there is no data yet).
  plot_training_curves({}, path);
  EXPECT_EQ(read_image(path).width, 1000);
  std::filesystem::remove(path);
}

}  // namespace rayonet

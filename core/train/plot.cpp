#include "core/train/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/io/atomic_file.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

struct Series {
  std::string label;
  cv::Scalar colour;
  std::vector<cv::Point2d> points;  // (step, value)
};

Series collect(const std::vector<nlohmann::json>& records, const char* key, std::string label, cv::Scalar colour) {
  Series s{std::move(label), colour, {}};
  for (const nlohmann::json& r : records)
    if (r.contains(key) && r[key].is_number()) {
      const double v = r[key].get<double>();
      if (std::isfinite(v)) s.points.emplace_back(r["step"].get<double>(), v);
    }
  return s;
}

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, std::abs(v) >= 100 || v == std::floor(v) ? "%.0f" : "%.3g", v);
  return text;
}

// One panel in `area`: axes with min/max tick labels, a line per series, a legend.
void draw_panel(cv::Mat& canvas, cv::Rect area, const std::string& title, std::vector<Series> series,
                bool from_zero, bool log_y = false) {
  // A log axis plots log10 of the (positive) values and labels its ends with the values.
  if (log_y)
    for (Series& s : series) {
      std::vector<cv::Point2d> kept;
      for (const cv::Point2d& p : s.points)
        if (p.y > 0) kept.emplace_back(p.x, std::log10(p.y));
      s.points = std::move(kept);
    }
  const auto shown = [&](double y) { return log_y ? std::pow(10.0, y) : y; };
  const cv::Scalar black(0, 0, 0), grey(200, 200, 200);
  const cv::Rect plot(area.x + 60, area.y + 30, area.width - 80, area.height - 70);
  cv::putText(canvas, title, {area.x + 60, area.y + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const Series& s : series)
    for (const cv::Point2d& p : s.points) {
      x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
    }
  cv::rectangle(canvas, plot, black, 1);
  if (x0 > x1) {
    cv::putText(canvas, "no data yet", {plot.x + 10, plot.y + plot.height / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1,
                cv::LINE_AA);
    return;
  }
  if (from_zero) y0 = std::min(y0, 0.0);
  if (x1 == x0) x1 = x0 + 1;
  if (y1 == y0) y1 = y0 + 1;
  const auto at = [&](cv::Point2d p) {
    return cv::Point(plot.x + static_cast<int>((p.x - x0) / (x1 - x0) * plot.width),
                     plot.y + plot.height - static_cast<int>((p.y - y0) / (y1 - y0) * plot.height));
  };
  for (int i = 1; i < 4; ++i) {
    const int y = plot.y + plot.height * i / 4;
    cv::line(canvas, {plot.x + 1, y}, {plot.x + plot.width - 1, y}, grey, 1);
  }
  const auto label = [&](const std::string& text, cv::Point p) {
    cv::putText(canvas, text, p, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
  };
  label(number(shown(y1)), {area.x + 5, plot.y + 5});
  label(number(shown(y0)), {area.x + 5, plot.y + plot.height});
  label(number(x0), {plot.x, plot.y + plot.height + 15});
  label(number(x1) + " steps", {plot.x + plot.width - 70, plot.y + plot.height + 15});
  int legend_y = plot.y + plot.height + 35;
  int legend_x = plot.x;
  for (const Series& s : series) {
    for (std::size_t i = 1; i < s.points.size(); ++i)
      cv::line(canvas, at(s.points[i - 1]), at(s.points[i]), s.colour, 2, cv::LINE_AA);
    if (s.points.size() == 1) cv::circle(canvas, at(s.points[0]), 3, s.colour, cv::FILLED);
    cv::line(canvas, {legend_x, legend_y - 4}, {legend_x + 20, legend_y - 4}, s.colour, 2);
    std::string text = s.label;
    if (!s.points.empty()) text += " (last " + number(shown(s.points.back().y)) + ")";
    label(text, {legend_x + 25, legend_y});
    legend_x += 230;
  }
}

}  // namespace

void plot_training_curves(const std::vector<nlohmann::json>& records, const std::string& png_path) {
  cv::Mat canvas(360, 1000, CV_8UC3, cv::Scalar(255, 255, 255));
  draw_panel(canvas, {0, 0, 500, 360}, "loss (BCE summed over 128 samples, log scale)",
             {collect(records, "loss", "train", {200, 100, 30}), collect(records, "val_loss", "val", {30, 30, 220})},
             false, true);
  draw_panel(canvas, {500, 0, 500, 360}, "validation ray IoU at threshold",
             {collect(records, "val_iou", "val IoU", {40, 160, 40})}, true);
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", canvas, png)) throw Error("cannot encode the training curves PNG");
  write_file_atomically(png_path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  });
}

}  // namespace rayonet

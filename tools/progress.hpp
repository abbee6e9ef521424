// A one-line progress bar on stderr for long work, redrawn in place when stderr is a terminal
// and printed at most every 10% otherwise (logs stay short).
#pragma once

#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace rayonet::tools {

class ProgressBar {
 public:
  // `start`: when the work began, if before the bar (elapsed time and ETA count from it).
  ProgressBar(std::string label, std::int64_t total,
              std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now())
      : label_(std::move(label)), total_(total), tty_(isatty(fileno(stderr))), start_(start) {}

  // `status` follows the bar (e.g. the current loss).
  void update(std::int64_t done, const std::string& status = "") {
    const int percent = total_ > 0 ? static_cast<int>(100 * done / total_) : 100;
    if (!tty_ && percent / 10 == last_decile_ && done != total_) return;
    last_decile_ = percent / 10;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double eta = done > 0 ? s * static_cast<double>(total_ - done) / static_cast<double>(done) : 0.0;
    const int width = 30, filled = width * percent / 100;
    std::fprintf(stderr, "%s%s [%s%s] %3d%% %lld/%lld  %.1fs elapsed, ETA %.1fs%s%s%s", tty_ ? "\r" : "", label_.c_str(),
                 std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - filled), ' ').c_str(), percent,
                 static_cast<long long>(done), static_cast<long long>(total_), s, eta, status.empty() ? "" : "  ",
                 status.c_str(), tty_ ? "\033[K" : "\n");
    if (tty_ && done == total_) std::fprintf(stderr, "\n");
  }

 private:
  std::string label_;
  std::int64_t total_;
  bool tty_;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace rayonet::tools

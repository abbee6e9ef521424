// The run's metrics as JSON Lines (run/log.jsonl): one object per record, each with "step";
// training records carry "loss", validation records "val_loss" and "val_iou". Appended and
// flushed record by record, so a crash loses at most the line being written.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace rayonet {

class MetricsLog {
 public:
  explicit MetricsLog(std::string path) : path_(std::move(path)) {}

  void append(const nlohmann::json& record) const;
  // Every record in the file; a torn last line (a crash mid-write) is ignored.
  std::vector<nlohmann::json> read() const;
  // Drops the records after `step` (a resumed run repeats those steps), atomically.
  void truncate_after(std::int64_t step) const;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace rayonet

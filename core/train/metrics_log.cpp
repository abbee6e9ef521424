#include "core/train/metrics_log.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>

#include "core/io/atomic_file.hpp"
#include "runtime/error.hpp"

namespace rayonet {

void MetricsLog::append(const nlohmann::json& record) const {
  errno = 0;
  std::ofstream out(path_, std::ios::app);
  out << record.dump() << "\n";
  out.flush();
  if (!out)  // errno says why (ENOSPC, EACCES, ...) where the stream's last call set it
    throw Error("cannot append to the training log '" + path_ + "'" + (errno ? std::string(": ") + std::strerror(errno) : ""));
}

std::vector<nlohmann::json> MetricsLog::read() const {
  std::vector<nlohmann::json> records;
  std::ifstream in(path_);
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    try {
      nlohmann::json j = nlohmann::json::parse(line);
      if (j.is_object() && j.contains("step")) records.push_back(std::move(j));
    } catch (const nlohmann::json::exception&) {
      // a line cut short by a crash
    }
  }
  return records;
}

void MetricsLog::truncate_after(std::int64_t step) const {
  const std::vector<nlohmann::json> records = read();
  write_file_atomically(path_, [&](std::ostream& out) {
    for (const nlohmann::json& r : records)
      if (r["step"].get<std::int64_t>() <= step) out << r.dump() << "\n";
  });
}

}  // namespace rayonet

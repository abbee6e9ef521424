#include "core/io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "runtime/error.hpp"

namespace rayonet {

namespace fs = std::filesystem;

static void fsync_path(const fs::path& p, int flags) {
  const int fd = ::open(p.c_str(), flags);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& write) {
  static std::atomic<unsigned> counter{0};
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const fs::path tmp = dir / ("." + target.filename().string() + ".tmp." + std::to_string(::getpid()) + "." +
                              std::to_string(counter++));
  std::error_code ec;
  try {
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw Error("cannot create '" + tmp.string() + "': " + std::strerror(errno));
      write(out);
      out.flush();
      if (!out) throw Error("writing '" + tmp.string() + "' failed (disk full?)");
    }
    const int fd = ::open(tmp.c_str(), O_RDONLY);
    if (fd < 0 || ::fsync(fd) != 0) {
      if (fd >= 0) ::close(fd);
      throw Error("fsync of '" + tmp.string() + "' failed: " + std::strerror(errno));
    }
    ::close(fd);
    fs::rename(tmp, target, ec);
    if (ec) throw Error("cannot move '" + tmp.string() + "' to '" + path + "': " + ec.message());
    fsync_path(dir, O_RDONLY | O_DIRECTORY);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
}

}  // namespace rayonet

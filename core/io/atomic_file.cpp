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
  // The stream hides the failing call's errno; it is read right after the call.
  const auto failed = [&](const std::string& what) {
    const int e = errno;
    return Error("cannot write '" + path + "': " + what + " '" + tmp.string() + "' failed" +
                 (e != 0 ? std::string(": ") + std::strerror(e) : std::string()) +
                 (e == ENOSPC || e == EFBIG || e == EDQUOT ? " (disk full or file size limit)" : "") + "; '" + path +
                 "' keeps its previous content");
  };
  std::error_code ec;
  try {
    {
      errno = 0;
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw failed("creating");
      write(out);
      out.flush();
      if (!out) throw failed("writing");
    }
    errno = 0;
    const int fd = ::open(tmp.c_str(), O_RDONLY);
    if (fd < 0 || ::fsync(fd) != 0) {
      const Error e = failed("fsync of");
      if (fd >= 0) ::close(fd);
      throw e;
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

void remove_interrupted_writes(const std::string& path) {
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string prefix = "." + target.filename().string() + ".tmp.";
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(prefix, 0) == 0) {
      std::error_code ignored;
      fs::remove(it->path(), ignored);
    }
  }
}

}  // namespace rayonet

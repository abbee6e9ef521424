// Writing files so that a crash or a full disk never leaves a half-written file under the
// final name: write a temporary file beside it, fsync, rename over the target, fsync the folder.
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace rayonet {

// Calls write(out) on a stream to a temporary file and moves it to `path` when write returns
// and every byte reached the disk. On any failure (including an exception from write) the
// temporary file is removed, `path` keeps its old content, and Error is thrown naming the path.
void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& write);

// Removes the temporary files that writes to `path` left behind when their process was
// killed (a kill between creating and renaming one); `path` itself is not touched. Only for
// files that no other process is writing at the same time.
void remove_interrupted_writes(const std::string& path);

}  // namespace rayonet

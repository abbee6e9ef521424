// numpy's .npz archives (np.savez, np.savez_compressed): a zip file of .npy members, stored or
// deflated, read with libzip.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/io/npy.hpp"

struct zip;  // libzip's archive handle (zip_t); libzip stays out of this header

namespace rayonet {

// An open .npz archive. Opening checks that the file is a consistent zip archive; reading an
// array decompresses its member (CRC checked) and parses it with parse_npy. Errors name the
// file, and the array where one is involved. Not for use from several threads at once.
class NpzFile {
 public:
  explicit NpzFile(const std::string& path);
  ~NpzFile();
  NpzFile(NpzFile&&) noexcept;
  NpzFile& operator=(NpzFile&&) noexcept;

  const std::string& path() const { return path_; }
  // The arrays' names in archive order, as numpy's NpzFile.files lists them: the member names
  // without their ".npy" suffix.
  const std::vector<std::string>& names() const { return names_; }
  // `name` with or without the ".npy" suffix.
  bool contains(const std::string& name) const;
  // The array `name` (with or without ".npy"); an Error names the file and the array when it
  // is absent or corrupt.
  NpyArray read(const std::string& name) const;

 private:
  struct Closer {
    void operator()(zip* archive) const;
  };

  // Index into names_ of `name`, or names_.size() when absent.
  std::size_t find(const std::string& name) const;

  std::string path_;
  std::unique_ptr<zip, Closer> archive_;
  std::vector<std::string> names_;  // names_[i] is zip entry i
};

}  // namespace rayonet

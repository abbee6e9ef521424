#include "core/io/npz.hpp"

#include <zip.h>

#include "runtime/error.hpp"

namespace rayonet {

namespace {

constexpr const char kSuffix[] = ".npy";
// A member's claimed uncompressed size is checked before anything is allocated: deflate
// cannot expand by more than 1032:1, a stored member is its compressed bytes, and no array
// rayonet reads comes near 4 GiB.
constexpr zip_uint64_t kMaxDeflateRatio = 1032;
constexpr zip_uint64_t kMaxMemberBytes = zip_uint64_t{4} << 30;

std::string strip_suffix(const std::string& name) {
  const std::size_t n = sizeof kSuffix - 1;
  if (name.size() > n && name.compare(name.size() - n, n, kSuffix) == 0) return name.substr(0, name.size() - n);
  return name;
}

std::string libzip_message(int code) {
  zip_error_t error;
  zip_error_init_with_code(&error, code);
  std::string message = zip_error_strerror(&error);
  zip_error_fini(&error);
  return message;
}

}  // namespace

void NpzFile::Closer::operator()(zip* archive) const { zip_discard(archive); }

NpzFile::NpzFile(const std::string& path) : path_(path) {
  int code = 0;
  archive_.reset(zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code));
  if (!archive_ && (code == ZIP_ER_NOENT || code == ZIP_ER_OPEN || code == ZIP_ER_READ))
    throw Error("npz: cannot open '" + path + "': " + libzip_message(code));
  if (!archive_)
    throw Error("npz: '" + path + "' cannot be opened as a zip archive (truncated or not an .npz?): " +
                libzip_message(code));
  const zip_int64_t entries = zip_get_num_entries(archive_.get(), 0);
  for (zip_int64_t i = 0; i < entries; ++i) {
    const char* name = zip_get_name(archive_.get(), static_cast<zip_uint64_t>(i), 0);
    if (!name) throw Error("npz: '" + path + "': cannot read the name of member " + std::to_string(i));
    names_.push_back(strip_suffix(name));
  }
}

NpzFile::~NpzFile() = default;
NpzFile::NpzFile(NpzFile&&) noexcept = default;
NpzFile& NpzFile::operator=(NpzFile&&) noexcept = default;

std::size_t NpzFile::find(const std::string& name) const {
  const std::string wanted = strip_suffix(name);
  std::size_t i = 0;
  while (i < names_.size() && names_[i] != wanted) ++i;
  return i;
}

bool NpzFile::contains(const std::string& name) const { return find(name) < names_.size(); }

NpyArray NpzFile::read(const std::string& name) const {
  const std::size_t i = find(name);
  const std::string source = "'" + path_ + "' array '" + strip_suffix(name) + "'";
  if (i == names_.size()) {
    std::string list;
    for (const std::string& n : names_) list += (list.empty() ? "" : ", ") + n;
    throw Error("npz: " + source + " is missing (the archive holds: " + (list.empty() ? "nothing" : list) + ")");
  }
  zip* archive = archive_.get();
  zip_stat_t stat;
  zip_stat_init(&stat);
  if (zip_stat_index(archive, i, 0, &stat) != 0 || !(stat.valid & ZIP_STAT_SIZE) ||
      !(stat.valid & ZIP_STAT_COMP_SIZE) || !(stat.valid & ZIP_STAT_COMP_METHOD))
    throw Error("npz: " + source + ": cannot read its size: " + zip_strerror(archive));
  const bool stored = stat.comp_method == ZIP_CM_STORE;
  const zip_uint64_t limit = stored ? stat.comp_size : kMaxDeflateRatio * stat.comp_size + 1024;
  if (stat.size > kMaxMemberBytes || stat.size > limit)
    throw Error("npz: " + source + " claims " + std::to_string(stat.size) + " bytes uncompressed from " +
                std::to_string(stat.comp_size) + (stored ? " stored" : " compressed") + " bytes (more than " +
                (stat.size > kMaxMemberBytes ? std::to_string(kMaxMemberBytes) + " bytes, the most rayonet reads"
                                             : std::string(stored ? "a stored member holds" : "deflate can expand to")) +
                "): the archive is corrupt");
  zip_file_t* file = zip_fopen_index(archive, i, 0);
  if (!file) throw Error("npz: " + source + ": cannot open it: " + zip_strerror(archive));
  std::string data(static_cast<std::size_t>(stat.size), '\0');
  zip_uint64_t done = 0;
  std::string failure;
  while (done < stat.size) {
    const zip_int64_t got = zip_fread(file, data.data() + done, stat.size - done);
    if (got <= 0) {
      failure = got < 0 ? zip_file_strerror(file) : "ends early";
      break;
    }
    done += static_cast<zip_uint64_t>(got);
  }
  if (failure.empty()) {  // one more read reaches the end, where libzip checks the CRC
    char extra;
    const zip_int64_t got = zip_fread(file, &extra, 1);
    if (got != 0) failure = got < 0 ? zip_file_strerror(file) : "longer than its recorded size";
  }
  const int closed = zip_fclose(file);
  if (failure.empty() && closed != 0) failure = libzip_message(closed);
  if (!failure.empty())
    throw Error("npz: " + source + ": cannot decompress it (" + failure + "; the archive is corrupt)");
  return parse_npy(data, source);
}

}  // namespace rayonet

#include "core/io/safetensors.hpp"

#include <Eigen/Core>  // Eigen::half for F16 conversion
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <numeric>
#include <set>
#include <string_view>

#include "core/io/atomic_file.hpp"
#include "runtime/error.hpp"
#include "runtime/hash.hpp"

namespace rayonet {

namespace {

constexpr std::uint64_t kMaxHeaderBytes = 100u << 20;  // the format's own limit
constexpr std::int64_t kMaxElements = 1ll << 40;        // per tensor; its bytes must be in the file too
const std::string kChecksumKey = "rayonet_checksum";

// FNV-1a's step over 8-byte words (the tail byte by byte): 8x fewer multiplies than bytes,
// which matters for checkpoints of hundreds of MB. Each step is a bijection of the state, so
// a changed word always changes the result.
std::uint64_t fnv1a64_words(std::string_view bytes, std::uint64_t h) {
  const std::size_t words = bytes.size() / 8;
  for (std::size_t i = 0; i < words; ++i) {
    std::uint64_t w;
    std::memcpy(&w, bytes.data() + 8 * i, 8);
    h ^= w;
    h *= 1099511628211ull;
  }
  return fnv1a64(bytes.substr(8 * words), h);
}

// Over the header as JSON without the checksum entry, then the data area: any changed byte
// of either changes it.
std::string checksum(nlohmann::json header, const std::string& data) {
  if (header.contains("__metadata__")) {
    header["__metadata__"].erase(kChecksumKey);
    if (header["__metadata__"].empty()) header.erase("__metadata__");
  }
  return hex64(fnv1a64_words(data, fnv1a64(header.dump())));
}

std::size_t dtype_size(DType d) {
  switch (d) {
    case DType::F32:
      return 4;
    case DType::F16:
      return 2;
    case DType::I64:
      return 8;
    case DType::U8:
      return 1;
  }
  return 0;
}

bool parse_dtype(const std::string& s, DType& d) {
  if (s == "F32") d = DType::F32;
  else if (s == "F16") d = DType::F16;
  else if (s == "I64") d = DType::I64;
  else if (s == "U8") d = DType::U8;
  else return false;
  return true;
}

// The host is little-endian (x86-64, arm64), as the format requires; no byte swapping.
void encode(const HostTensor& t, std::string& out) {
  const std::size_t n = static_cast<std::size_t>(t.numel());
  if (n == 0) return;  // empty vectors may have no storage to copy from
  const std::size_t start = out.size();
  out.resize(start + n * dtype_size(t.dtype));
  char* dst = out.data() + start;
  switch (t.dtype) {
    case DType::F32:
      std::memcpy(dst, t.values.data(), n * 4);
      break;
    case DType::F16:
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::half h(t.values[i]);
        std::memcpy(dst + 2 * i, &h, 2);
      }
      break;
    case DType::I64:
      std::memcpy(dst, t.ints.data(), n * 8);
      break;
    case DType::U8:
      std::memcpy(dst, t.bytes.data(), n);
      break;
  }
}

// out = the n values of type T at src.
template <class T>
void copy_values(const char* src, std::size_t n, std::vector<T>& out) {
  out.resize(n);
  std::memcpy(out.data(), src, n * sizeof(T));
}

void decode(const char* src, HostTensor& t) {
  const std::size_t n = static_cast<std::size_t>(t.numel());
  if (n == 0) return;
  switch (t.dtype) {
    case DType::F32:
      copy_values(src, n, t.values);
      break;
    case DType::F16:
      t.values.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        Eigen::half h;
        std::memcpy(&h, src + 2 * i, 2);
        t.values[i] = static_cast<float>(h);
      }
      break;
    case DType::I64:
      copy_values(src, n, t.ints);
      break;
    case DType::U8:
      copy_values(src, n, t.bytes);
      break;
  }
}

// The reader's error: the file and what is wrong with it.
Error invalid_file(const std::string& path, const std::string& why) {
  return Error("'" + path + "' is not a valid safetensors file: " + why);
}

// The header's JSON text and the data area after it.
struct FileParts {
  std::string header, data;
};

FileParts read_parts(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open '" + path + "'");
  std::error_code ec;
  const std::uint64_t file_size = std::filesystem::file_size(path, ec);
  if (ec) throw Error("cannot read the size of '" + path + "': " + ec.message());
  if (file_size < 8) throw invalid_file(path, "shorter than its 8-byte header length");
  std::uint64_t length = 0;
  in.read(reinterpret_cast<char*>(&length), 8);
  if (length > kMaxHeaderBytes || length > file_size - 8)
    throw invalid_file(path, "header length " + std::to_string(length) + " exceeds the file");
  FileParts parts{std::string(length, '\0'), {}};
  if (!in.read(parts.header.data(), static_cast<std::streamsize>(length))) throw invalid_file(path, "header truncated");
  const std::uint64_t data_size = file_size - 8 - length;
  parts.data.assign(data_size, '\0');
  if (!in.read(parts.data.data(), static_cast<std::streamsize>(data_size))) throw invalid_file(path, "data truncated");
  return parts;
}

nlohmann::json parse_header(const std::string& path, const std::string& text) {
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw invalid_file(path, std::string("header is not JSON (") + e.what() + ")");
  }
  if (!header.is_object()) throw invalid_file(path, "header is not a JSON object");
  return header;
}

// The string entries of __metadata__ but the checksum.
void read_metadata(const std::string& path, const nlohmann::json& entry, std::map<std::string, std::string>& metadata) {
  if (!entry.is_object()) throw invalid_file(path, "__metadata__ is not an object");
  for (const auto& [k, v] : entry.items()) {
    if (k == kChecksumKey) continue;
    if (!v.is_string()) throw invalid_file(path, "metadata value of '" + k + "' is not a string");
    metadata[k] = v.get<std::string>();
  }
}

// Tensor `name` of the header, its values decoded from `data`; range = its data_offsets.
HostTensor read_tensor(const std::string& path, const std::string& name, const nlohmann::json& entry,
                       const std::string& data, std::pair<std::uint64_t, std::uint64_t>& range) {
  const auto fail = [&](const std::string& why) { return invalid_file(path, why); };
  HostTensor t;
  t.name = name;
  if (!entry.is_object() || !entry.contains("dtype") || !entry.contains("shape") || !entry.contains("data_offsets"))
    throw fail("entry '" + name + "' needs dtype, shape and data_offsets");
  const auto& dt = entry["dtype"];
  if (!dt.is_string() || !parse_dtype(dt.get<std::string>(), t.dtype))
    throw fail("tensor '" + name + "' has unsupported dtype " + dt.dump() + " (rayonet reads F32, F16, I64, U8)");
  const auto& shape = entry["shape"];
  if (!shape.is_array()) throw fail("shape of '" + name + "' is not an array");
  std::int64_t numel = 1;  // capped as it grows, so that the product cannot overflow
  for (const auto& d : shape) {
    if (!d.is_number_integer() || d.get<std::int64_t>() < 0)
      throw fail("shape of '" + name + "' has an invalid dimension " + d.dump());
    const std::int64_t size = d.get<std::int64_t>();
    if (size > 0 && numel > kMaxElements / size)
      throw fail("shape of '" + name + "' " + shape.dump() + " has more than 2^40 elements");
    numel *= size;
    t.shape.push_back(size);
  }
  const auto& off = entry["data_offsets"];
  if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
    throw fail("data_offsets of '" + name + "' must be two non-negative integers");
  const std::uint64_t begin = off[0].get<std::uint64_t>(), end = off[1].get<std::uint64_t>();
  if (begin > end || end > data.size())
    throw fail("data_offsets of '" + name + "' [" + std::to_string(begin) + ", " + std::to_string(end) +
               ") lie outside the " + std::to_string(data.size()) + "-byte data area");
  if (end - begin != static_cast<std::uint64_t>(numel) * dtype_size(t.dtype))
    throw fail("tensor '" + name + "' spans " + std::to_string(end - begin) + " bytes but " + dtype_name(t.dtype) +
               " " + shape_string(t.shape) + " needs " + std::to_string(numel * static_cast<std::int64_t>(dtype_size(t.dtype))));
  decode(data.data() + begin, t);
  range = {begin, end};
  return t;
}

// The tensors' indices in data order, checked to tile the data area exactly: no overlaps, no
// holes.
std::vector<std::size_t> data_order(const std::string& path,
                                    const std::vector<std::pair<std::uint64_t, std::uint64_t>>& ranges,
                                    std::uint64_t data_size) {
  std::vector<std::size_t> order(ranges.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return ranges[a] < ranges[b]; });
  std::uint64_t pos = 0;
  for (std::size_t i : order) {
    if (ranges[i].first != pos)
      throw invalid_file(path, "tensor data overlaps or leaves a gap at byte " + std::to_string(pos));
    pos = ranges[i].second;
  }
  if (pos != data_size)
    throw invalid_file(path, "data area has " + std::to_string(data_size - pos) + " trailing bytes");
  return order;
}

// Files from other writers carry no checksum; ours must match theirs.
void check_checksum(const std::string& path, const nlohmann::json& header, const std::string& data) {
  if (!header.contains("__metadata__") || !header["__metadata__"].is_object()) return;
  const nlohmann::json& metadata = header["__metadata__"];
  if (metadata.contains(kChecksumKey)) {
    const nlohmann::json& saved = metadata[kChecksumKey];
    if (!saved.is_string() || saved.get<std::string>() != checksum(header, data))
      throw invalid_file(path, "its checksum does not match its content (the file is corrupt)");
  }
  // A byte changed in the checksum's own key would make the file pass for one without.
  for (const auto& item : metadata.items()) {
    const std::string& key = item.key();
    if (key.size() == kChecksumKey.size() &&
        std::inner_product(key.begin(), key.end(), kChecksumKey.begin(), 0, std::plus<>(), std::not_equal_to<>()) == 1)
      throw invalid_file(path, "metadata key '" + key + "' is its checksum key with a byte changed (the file is corrupt)");
  }
}

}  // namespace

std::string dtype_name(DType d) {
  switch (d) {
    case DType::F32:
      return "F32";
    case DType::F16:
      return "F16";
    case DType::I64:
      return "I64";
    case DType::U8:
      return "U8";
  }
  return "?";
}

const HostTensor* TensorFile::find(const std::string& name) const {
  for (const auto& t : tensors)
    if (t.name == name) return &t;
  return nullptr;
}

void save_safetensors(const std::string& path, const TensorFile& file) {
  nlohmann::json header = nlohmann::json::object();
  if (!file.metadata.empty()) header["__metadata__"] = file.metadata;
  std::string data;
  std::set<std::string> names;
  for (const auto& t : file.tensors) {
    if (t.name.empty() || t.name == "__metadata__") throw Error("safetensors: invalid tensor name '" + t.name + "'");
    if (!names.insert(t.name).second) throw Error("safetensors: duplicate tensor name '" + t.name + "'");
    const std::size_t have = t.dtype == DType::I64  ? t.ints.size()
                             : t.dtype == DType::U8 ? t.bytes.size()
                                                    : t.values.size();
    if (static_cast<std::int64_t>(have) != t.numel())
      throw Error("safetensors: tensor '" + t.name + "' has " + std::to_string(have) + " values for shape " +
                  shape_string(t.shape));
    const std::size_t begin = data.size();
    encode(t, data);
    header[t.name] = {{"dtype", dtype_name(t.dtype)}, {"shape", t.shape}, {"data_offsets", {begin, data.size()}}};
  }
  header["__metadata__"][kChecksumKey] = checksum(header, data);
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // keep the data 8-byte aligned
  const std::uint64_t length = text.size();
  write_file_atomically(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(&length), 8);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
  });
}

TensorFile load_safetensors(const std::string& path) {
  const FileParts parts = read_parts(path);
  const nlohmann::json header = parse_header(path, parts.header);
  TensorFile file;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
  for (const auto& [name, entry] : header.items()) {
    if (name == "__metadata__") {
      read_metadata(path, entry, file.metadata);
      continue;
    }
    std::pair<std::uint64_t, std::uint64_t> range;
    file.tensors.push_back(read_tensor(path, name, entry, parts.data, range));
    ranges.push_back(range);
  }
  const std::vector<std::size_t> order = data_order(path, ranges, parts.data.size());
  // Checked last, so that the errors above name what is wrong where they can.
  check_checksum(path, header, parts.data);

  // File order = data order, as the writer lays them out.
  std::vector<HostTensor> sorted;
  for (std::size_t i : order) sorted.push_back(std::move(file.tensors[i]));
  file.tensors = std::move(sorted);
  return file;
}

}  // namespace rayonet

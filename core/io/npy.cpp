#include "core/io/npy.hpp"

#include <Eigen/Core>  // Eigen::half for F16 conversion
#include <cctype>
#include <cstring>
#include <fstream>
#include <iterator>
#include <utility>

#include "runtime/error.hpp"

namespace rayonet {

namespace {

constexpr std::int64_t kMaxElements = 1ll << 40;

// A Python literal of the kinds numpy's header holds: strings, integers, True, False, None,
// tuples or lists, dicts with string keys.
struct PyValue {
  enum class Kind { String, Int, Bool, None, Sequence, Dict };
  Kind kind = Kind::None;
  std::string text;
  std::int64_t integer = 0;
  bool boolean = false;
  std::vector<PyValue> items;
  std::vector<std::pair<std::string, PyValue>> entries;
};

// Recursive descent over the header text; whitespace and trailing commas are allowed wherever
// Python allows them.
class LiteralParser {
 public:
  LiteralParser(const std::string& text, const std::string& source) : text_(text), source_(source) {}

  PyValue parse() {
    PyValue v = value();
    skip_space();
    if (pos_ != text_.size()) fail("has unexpected text after the dict");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& why) const {
    throw Error("npy: " + source_ + ": the header " + why + " (at character " + std::to_string(pos_) + " of '" +
                text_ + "')");
  }

  void skip_space() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }

  char peek() {
    skip_space();
    if (pos_ >= text_.size()) fail("ends early");
    return text_[pos_];
  }

  PyValue value() {
    // numpy's header nests two deep (a tuple in the dict); a hostile one must not exhaust the stack.
    if (depth_ >= kMaxDepth) fail("nests deeper than " + std::to_string(kMaxDepth) + " levels");
    const char c = peek();
    if (c == '\'' || c == '"') return string();
    if (c == '(') return sequence(')');
    if (c == '[') return sequence(']');
    if (c == '{') return dict();
    if (c == '-' || std::isdigit(static_cast<unsigned char>(c))) return integer();
    if (std::isalpha(static_cast<unsigned char>(c))) return word();
    fail(std::string("has an unexpected character '") + c + "'");
  }

  PyValue string() {
    const char quote = text_[pos_++];
    PyValue v;
    v.kind = PyValue::Kind::String;
    while (pos_ < text_.size() && text_[pos_] != quote) {
      if (text_[pos_] == '\\' && pos_ + 1 < text_.size()) ++pos_;
      v.text += text_[pos_++];
    }
    if (pos_ >= text_.size()) fail("has an unterminated string");
    ++pos_;
    return v;
  }

  PyValue integer() {
    PyValue v;
    v.kind = PyValue::Kind::Int;
    const bool negative = text_[pos_] == '-';
    if (negative) ++pos_;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_]))) {
      if (pos_ - start >= 18) fail("has an integer too large");
      v.integer = 10 * v.integer + (text_[pos_++] - '0');
    }
    if (pos_ == start) fail("has a '-' without digits");
    if (pos_ < text_.size() && (text_[pos_] == 'L' || text_[pos_] == 'l')) ++pos_;  // Python 2 longs
    if (negative) v.integer = -v.integer;
    return v;
  }

  PyValue word() {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && std::isalnum(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    const std::string w = text_.substr(start, pos_ - start);
    PyValue v;
    if (w == "True" || w == "False") {
      v.kind = PyValue::Kind::Bool;
      v.boolean = w == "True";
    } else if (w != "None") {
      pos_ = start;
      fail("has an unknown name '" + w + "'");
    }
    return v;
  }

  // Items separated by commas, a trailing comma allowed: "(3, 4)", "(3,)", "()".
  template <class Item>
  void comma_separated(char close, Item item) {
    ++pos_;  // the opening bracket
    while (peek() != close) {
      item();
      if (peek() == ',') ++pos_;
      else if (peek() != close) fail(std::string("expects ',' or '") + close + "'");
    }
    ++pos_;
  }

  PyValue sequence(char close) {
    PyValue v;
    v.kind = PyValue::Kind::Sequence;
    const Nested nested(depth_);
    comma_separated(close, [&] { v.items.push_back(value()); });
    return v;
  }

  PyValue dict() {
    PyValue v;
    v.kind = PyValue::Kind::Dict;
    const Nested nested(depth_);
    comma_separated('}', [&] {
      const PyValue key = value();
      if (key.kind != PyValue::Kind::String) fail("has a dict key that is not a string");
      if (peek() != ':') fail("expects ':' after the key '" + key.text + "'");
      ++pos_;
      v.entries.emplace_back(key.text, value());
    });
    return v;
  }

  // Counts one level of brackets while it lives.
  struct Nested {
    explicit Nested(int& depth) : depth_(++depth) {}
    ~Nested() { --depth_; }
    Nested(const Nested&) = delete;
    Nested& operator=(const Nested&) = delete;
    int& depth_;
  };
  static constexpr int kMaxDepth = 32;

  const std::string& text_;
  const std::string& source_;
  std::size_t pos_ = 0;
  int depth_ = 0;
};

struct TypeInfo {
  const char* descr;
  NpyType type;
  std::size_t size;
};

constexpr TypeInfo kTypes[] = {{"<f2", NpyType::F16, 2}, {"<f4", NpyType::F32, 4}, {"<f8", NpyType::F64, 8},
                               {"<i4", NpyType::I32, 4}, {"<i8", NpyType::I64, 8}, {"|u1", NpyType::U8, 1},
                               {"|b1", NpyType::Bool, 1}};

const TypeInfo& parse_descr(const PyValue& descr, const std::string& source) {
  const auto fail = [&](const std::string& why) -> Error { return Error("npy: " + source + ": " + why); };
  if (descr.kind == PyValue::Kind::Sequence)
    throw fail("structured dtypes (records of named fields) are not supported");
  if (descr.kind != PyValue::Kind::String) throw fail("'descr' is not a string");
  for (const TypeInfo& t : kTypes)
    if (descr.text == t.descr) return t;
  const std::string& d = descr.text;
  if (d.find('O') != std::string::npos)
    throw fail("object arrays (dtype '" + d + "', pickled Python objects) are not supported");
  if (!d.empty() && d[0] == '>')
    throw fail("big-endian dtype '" + d + "' is not supported (save it little-endian, e.g. a.astype('<" +
               d.substr(1) + "'))");
  throw fail("unsupported dtype '" + d + "' (rayonet reads <f2, <f4, <f8, <i4, <i8, |u1, |b1)");
}

// Reorders the raw elements of a Fortran-order array (first index fastest) into C order.
std::string fortran_to_c_order(const char* src, const Shape& shape, std::size_t item_size) {
  const std::size_t n = static_cast<std::size_t>(shape_numel(shape)), dims = shape.size();
  std::string out(n * item_size, '\0');
  std::vector<std::size_t> stride(dims, 1), index(dims, 0);
  for (std::size_t k = 1; k < dims; ++k) stride[k] = stride[k - 1] * static_cast<std::size_t>(shape[k - 1]);
  std::size_t source = 0;  // the Fortran offset of C-order element c
  for (std::size_t c = 0; c < n; ++c) {
    std::memcpy(out.data() + c * item_size, src + source * item_size, item_size);
    for (std::size_t k = dims; k-- > 0;) {  // next C index: the last dimension moves fastest
      if (++index[k] < static_cast<std::size_t>(shape[k])) {
        source += stride[k];
        break;
      }
      source -= stride[k] * static_cast<std::size_t>(shape[k] - 1);
      index[k] = 0;
    }
  }
  return out;
}

template <class Stored, class Out>
void widen(const char* src, std::size_t n, std::vector<Out>& out) {
  out.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    Stored s;
    std::memcpy(&s, src + i * sizeof(Stored), sizeof(Stored));
    out[i] = static_cast<Out>(s);
  }
}

// The host is little-endian (x86-64, arm64), as the types read are; no byte swapping.
void decode(const char* src, NpyArray& a, const std::string& source) {
  const std::size_t n = static_cast<std::size_t>(a.numel());
  switch (a.type) {
    case NpyType::F16:
      widen<Eigen::half>(src, n, a.values);
      break;
    case NpyType::F32:
      widen<float>(src, n, a.values);
      break;
    case NpyType::F64:
      widen<double>(src, n, a.values);
      break;
    case NpyType::I32:
      widen<std::int32_t>(src, n, a.ints);
      break;
    case NpyType::I64:
      widen<std::int64_t>(src, n, a.ints);
      break;
    case NpyType::U8:
    case NpyType::Bool:
      a.bytes.assign(src, src + n);
      break;
  }
  if (a.type == NpyType::Bool)
    for (std::uint8_t b : a.bytes)
      if (b > 1) throw Error("npy: " + source + ": boolean array holds the byte value " + std::to_string(b));
}

const PyValue& entry(const PyValue& dict, const char* key, const std::string& source) {
  for (const auto& [k, v] : dict.entries)
    if (k == key) return v;
  throw Error("npy: " + source + ": the header has no '" + key + "'");
}

}  // namespace

NpyArray parse_npy(const std::string& data, const std::string& source) {
  const auto fail = [&](const std::string& why) -> Error { return Error("npy: " + source + ": " + why); };
  static const char kMagic[] = "\x93NUMPY";
  if (data.size() < 10 || data.compare(0, 6, kMagic) != 0) throw fail("not a .npy file (no \\x93NUMPY magic)");
  const int major = static_cast<unsigned char>(data[6]), minor = static_cast<unsigned char>(data[7]);
  if (major < 1 || major > 3 || minor != 0)
    throw fail("unsupported format version " + std::to_string(major) + "." + std::to_string(minor) +
               " (rayonet reads 1.0, 2.0 and 3.0)");
  const std::size_t length_bytes = major == 1 ? 2 : 4;
  if (data.size() < 8 + length_bytes) throw fail("truncated in its header length");
  std::size_t header_length = 0;
  for (std::size_t i = 0; i < length_bytes; ++i)
    header_length |= static_cast<std::size_t>(static_cast<unsigned char>(data[8 + i])) << (8 * i);
  const std::size_t data_start = 8 + length_bytes + header_length;
  if (data_start > data.size())
    throw fail("truncated: the header needs " + std::to_string(header_length) + " bytes, the file has " +
               std::to_string(data.size() - 8 - length_bytes));

  const std::string header = data.substr(8 + length_bytes, header_length);
  const PyValue dict = LiteralParser(header, source).parse();
  if (dict.kind != PyValue::Kind::Dict) throw fail("the header is not a dict: '" + header + "'");
  for (std::size_t i = 0; i < dict.entries.size(); ++i) {
    const std::string& key = dict.entries[i].first;
    if (key != "descr" && key != "fortran_order" && key != "shape")
      throw fail("the header has an unexpected key '" + key + "'");
    for (std::size_t j = 0; j < i; ++j)
      if (dict.entries[j].first == key) throw fail("the header repeats the key '" + key + "'");
  }

  NpyArray a;
  const TypeInfo& type = parse_descr(entry(dict, "descr", source), source);
  a.type = type.type;
  a.descr = type.descr;
  const PyValue& fortran = entry(dict, "fortran_order", source);
  if (fortran.kind != PyValue::Kind::Bool) throw fail("'fortran_order' is not True or False");
  const PyValue& shape = entry(dict, "shape", source);
  if (shape.kind != PyValue::Kind::Sequence) throw fail("'shape' is not a tuple");
  std::int64_t numel = 1;
  for (const PyValue& d : shape.items) {
    if (d.kind != PyValue::Kind::Int || d.integer < 0)
      throw fail("'shape' has a dimension that is not a non-negative integer");
    if (d.integer > 0 && numel > kMaxElements / d.integer) throw fail("'shape' has more than 2^40 elements");
    numel *= d.integer;
    a.shape.push_back(d.integer);
  }

  const std::size_t have = data.size() - data_start, need = static_cast<std::size_t>(numel) * type.size;
  if (have != need)
    throw fail(std::string(have < need ? "truncated: " : "size mismatch: ") + "the data has " + std::to_string(have) +
               " bytes, shape " + shape_string(a.shape) + " of " + type.descr + " needs " + std::to_string(need));
  const char* src = data.data() + data_start;
  if (fortran.boolean && a.shape.size() > 1) {
    const std::string reordered = fortran_to_c_order(src, a.shape, type.size);
    decode(reordered.data(), a, source);
  } else {
    decode(src, a, source);
  }
  return a;
}

NpyArray load_npy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("npy: cannot open '" + path + "'");
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw Error("npy: cannot read '" + path + "'");
  return parse_npy(data, "'" + path + "'");
}

}  // namespace rayonet

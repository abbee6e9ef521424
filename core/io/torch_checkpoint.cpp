#include "core/io/torch_checkpoint.hpp"

#include <zip.h>

#include <Eigen/Core>  // Eigen::half, Eigen::bfloat16
#include <cstring>
#include <fstream>
#include <map>
#include <memory>

#include "runtime/error.hpp"

namespace rayonet {

namespace {

using Kind = PickleValue::Kind;

// A member's claimed uncompressed size is checked before anything is allocated, as in npz.cpp:
// a stored member is its compressed bytes, deflate expands at most 1032:1, and no checkpoint
// member rayonet reads comes near 4 GiB.
constexpr zip_uint64_t kMaxDeflateRatio = 1032;
constexpr zip_uint64_t kMaxMemberBytes = zip_uint64_t{4} << 30;

// The legacy format's first pickle: 0x1950a86a20f9469cfc6c as LONG1's little-endian bytes.
const std::string kLegacyMagic("\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19", 10);
constexpr std::int64_t kLegacyProtocol = 1001;

enum class Element { F32, F16, BF16, F64, I64, I32, I16, I8, U8, Bool };

struct StorageType {
  Element element;
  std::size_t bytes;
};

const std::map<std::string, StorageType>& storage_types() {
  static const std::map<std::string, StorageType> types = {
      {"FloatStorage", {Element::F32, 4}}, {"HalfStorage", {Element::F16, 2}},  {"BFloat16Storage", {Element::BF16, 2}},
      {"DoubleStorage", {Element::F64, 8}}, {"LongStorage", {Element::I64, 8}}, {"IntStorage", {Element::I32, 4}},
      {"ShortStorage", {Element::I16, 2}}, {"CharStorage", {Element::I8, 1}},   {"ByteStorage", {Element::U8, 1}},
      {"BoolStorage", {Element::Bool, 1}}};
  return types;
}

const std::string kOrderedDict = "collections.OrderedDict";
const std::string kRebuildTensor = "torch._utils._rebuild_tensor_v2";
const std::string kRebuildParameter = "torch._utils._rebuild_parameter";

std::set<std::string> allowed_globals() {
  std::set<std::string> globals = {kOrderedDict, kRebuildTensor, kRebuildParameter};
  for (const auto& [name, type] : storage_types()) globals.insert("torch." + name);
  return globals;
}

struct ZipCloser {
  void operator()(zip* archive) const { zip_discard(archive); }
};

template <typename T>
T load_le(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);  // the storages are little-endian, as is every host rayonet runs on
  return v;
}

}  // namespace

// Unpickles a checkpoint into a TorchCheckpoint: the hooks register storages and views, which
// are checked as they appear; the storage bytes come from the zip members or, in the legacy
// format, from the records after the main pickle.
class TorchCheckpointReader {
 public:
  TorchCheckpointReader(TorchCheckpoint& out, std::string bytes, const std::string& source)
      : out_(out), bytes_(std::move(bytes)) {
    out_.source_ = source;
  }

  void read() {
    if (bytes_.compare(0, 4, "PK\x03\x04") == 0)
      read_zip();
    else if (bytes_.size() >= 2 && bytes_[0] == '\x80')
      read_legacy();
    else
      fail("is neither a zip-format nor a legacy-format PyTorch checkpoint (no zip or pickle header)");
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const { throw Error(out_.source_ + ": " + problem); }

  PickleHooks hooks(bool legacy) {
    PickleHooks h;
    h.globals = allowed_globals();
    h.persistent_load = [this, legacy](const PickleValue& pid) { return persistent_load(pid, legacy); };
    h.reduce = [this](const PickleValue& callable, const PickleValue& args) { return reduce(callable, args); };
    return h;
  }

  // ('storage', torch.<Type>Storage, key, location, numel) in the zip format, with a sixth
  // field view_metadata (None) in the legacy format.
  PickleValue* persistent_load(const PickleValue& pid, bool legacy) {
    const std::size_t fields = legacy ? 6 : 5;
    if (pid.kind != Kind::Tuple || pid.items.size() != fields || pid.items[0]->kind != Kind::String ||
        pid.items[0]->text != "storage")
      fail("persistent id " + pid.describe() + " is not ('storage', type, key, location, numel" +
           (legacy ? ", view_metadata)" : ")"));
    const PickleValue& type = *pid.items[1];
    const PickleValue& key = *pid.items[2];
    const PickleValue& numel = *pid.items[4];
    if (type.kind != Kind::Global || key.kind != Kind::String || numel.kind != Kind::Int || numel.integer < 0)
      fail("persistent id fields (" + type.describe() + ", " + key.describe() + ", " + numel.describe() +
           ") are not a storage type, a key and an element count");
    if (legacy && pid.items[5]->kind != Kind::None)
      fail("storage '" + key.text + "' is a view of another storage (view_metadata), which is not supported");
    const std::string type_name = type.text.substr(type.text.find('.') + 1);
    const std::uint64_t count = static_cast<std::uint64_t>(numel.integer);
    const auto found = index_.find(key.text);
    std::size_t index;
    if (found != index_.end()) {
      index = found->second;
      const TorchCheckpoint::Storage& s = out_.storages_[index];
      if (s.type != type_name || s.numel != count)
        fail("storage '" + key.text + "' is declared twice, as " + s.type + " of " + std::to_string(s.numel) +
             " and as " + type_name + " of " + std::to_string(count));
    } else {
      index = out_.storages_.size();
      index_[key.text] = index;
      out_.storages_.push_back({key.text, type_name, count, {}});
      if (archive_) load_zip_storage(out_.storages_.back());
    }
    PickleValue* v = arena().make(Kind::Opaque);
    v->text = "storage";
    v->integer = static_cast<std::int64_t>(index);
    return v;
  }

  PickleValue* reduce(const PickleValue& callable, const PickleValue& args) {
    const std::string& name = callable.text;
    if (name == kOrderedDict) {
      if (!args.items.empty()) fail("REDUCE of collections.OrderedDict with arguments is not allowed");
      return arena().make(Kind::Dict);
    }
    if (name == kRebuildParameter) {
      if (args.items.size() != 3 || !TorchCheckpoint::is_tensor(*args.items[0]))
        fail("REDUCE of " + name + " on " + args.describe() + " whose first item is not a tensor");
      return const_cast<PickleValue*>(args.items[0]);  // the arena owns it; a Parameter is its tensor
    }
    if (name == kRebuildTensor) return rebuild_tensor(args);
    fail("REDUCE of " + name + " is not allowed");
  }

  // _rebuild_tensor_v2(storage, storage_offset, size, stride, requires_grad, backward_hooks).
  PickleValue* rebuild_tensor(const PickleValue& args) {
    const auto ints = [](const PickleValue& t) {
      if (t.kind != Kind::Tuple) return false;
      for (const PickleValue* i : t.items)
        if (i->kind != Kind::Int || i->integer < 0) return false;
      return true;
    };
    const auto& a = args.items;
    if (a.size() != 6 || a[0]->kind != Kind::Opaque || a[0]->text != "storage" || a[1]->kind != Kind::Int ||
        a[1]->integer < 0 || !ints(*a[2]) || !ints(*a[3]) || a[2]->items.size() != a[3]->items.size())
      fail("REDUCE of " + kRebuildTensor + " on " + args.describe() +
           " that is not (storage, offset, sizes, strides, requires_grad, hooks) with equally many sizes and strides");
    TorchCheckpoint::View view;
    view.storage = static_cast<std::size_t>(a[0]->integer);
    view.offset = a[1]->integer;
    for (std::size_t d = 0; d < a[2]->items.size(); ++d) {
      view.size.push_back(a[2]->items[d]->integer);
      view.stride.push_back(a[3]->items[d]->integer);
    }
    check_view(view);
    PickleValue* v = arena().make(Kind::Opaque);
    v->text = "tensor";
    v->integer = static_cast<std::int64_t>(out_.views_.size());
    out_.views_.push_back(std::move(view));
    return v;
  }

  // The last element a view reaches, offset + sum (size - 1) x stride, must lie inside its
  // storage; every product and sum is checked for overflow.
  void check_view(const TorchCheckpoint::View& view) const {
    const TorchCheckpoint::Storage& s = out_.storages_[view.storage];
    const std::string what = "a tensor of sizes " + shape_string(view.size) + ", strides " + shape_string(view.stride) +
                             " at offset " + std::to_string(view.offset) + " in storage '" + s.key + "' of " +
                             std::to_string(s.numel) + " elements";
    std::int64_t numel = 1, last = view.offset;
    bool overflow = false;
    for (std::size_t d = 0; d < view.size.size(); ++d) {
      overflow |= __builtin_mul_overflow(numel, view.size[d], &numel);
      if (view.size[d] == 0) continue;
      std::int64_t reach;
      overflow |= __builtin_mul_overflow(view.size[d] - 1, view.stride[d], &reach);
      overflow |= __builtin_add_overflow(last, reach, &last);
    }
    if (overflow) fail(what + " overflows 64-bit indices");
    const auto storage_numel = static_cast<std::int64_t>(s.numel);
    if (numel > 0 ? last >= storage_numel : view.offset > storage_numel)
      fail(what + " reaches outside its storage (element " + std::to_string(last) + ")");
  }

  std::size_t element_bytes(const TorchCheckpoint::Storage& s) const {
    const auto it = storage_types().find(s.type);
    if (it == storage_types().end()) fail("storage '" + s.key + "' has the unknown type " + s.type);
    return it->second.bytes;
  }

  // numel x element size, refused when it overflows or exceeds `available` bytes.
  std::uint64_t storage_bytes(const TorchCheckpoint::Storage& s, std::uint64_t numel, std::uint64_t available,
                              const std::string& where) const {
    const std::uint64_t size = element_bytes(s);
    if (numel > available / size)
      fail("storage '" + s.key + "' claims " + std::to_string(numel) + " " + s.type + " elements (" +
           (numel > UINT64_MAX / size ? std::string("more than 2^64") : std::to_string(numel * size)) +
           " bytes) but " + where + " holds only " + std::to_string(available) + " bytes");
    return numel * size;
  }

  PickleArena& arena() { return out_.arena_; }

  // ---- zip format ----
  void read_zip() {
    zip_error_t error;
    zip_error_init(&error);
    zip_source_t* source = zip_source_buffer_create(bytes_.data(), bytes_.size(), 0, &error);
    if (!source) fail("cannot read it as a zip archive: " + std::string(zip_error_strerror(&error)));
    archive_.reset(zip_open_from_source(source, ZIP_RDONLY | ZIP_CHECKCONS, &error));
    if (!archive_) {
      zip_source_free(source);
      const std::string message = zip_error_strerror(&error);
      zip_error_fini(&error);
      fail("cannot be opened as a zip archive (truncated or corrupt?): " + message);
    }
    zip_error_fini(&error);
    // Every member sits under one top folder, the saved file's stem.
    const zip_int64_t entries = zip_get_num_entries(archive_.get(), 0);
    for (zip_int64_t i = 0; i < entries && prefix_.empty(); ++i) {
      const char* name = zip_get_name(archive_.get(), static_cast<zip_uint64_t>(i), 0);
      const std::string member = name ? name : "";
      const std::size_t slash = member.find('/');
      if (slash != std::string::npos && member.compare(slash, std::string::npos, "/data.pkl") == 0)
        prefix_ = member.substr(0, slash + 1);
    }
    if (prefix_.empty()) fail("the zip archive holds no <folder>/data.pkl: not a PyTorch checkpoint");
    if (zip_name_locate(archive_.get(), (prefix_ + "byteorder").c_str(), 0) >= 0) {
      const std::string order = member(prefix_ + "byteorder");
      if (order != "little") fail("its byteorder is '" + order.substr(0, 16) + "'; only little-endian is supported");
    }
    const std::string pickle = member(prefix_ + "data.pkl");
    std::size_t pos = 0;
    const PickleHooks h = hooks(false);
    out_.root_ = unpickle(pickle, pos, arena(), h, out_.source_ + " " + prefix_ + "data.pkl");
  }

  void load_zip_storage(TorchCheckpoint::Storage& s) {
    const std::string name = prefix_ + "data/" + s.key;
    zip_stat_t stat;
    zip_stat_init(&stat);
    if (zip_stat(archive_.get(), name.c_str(), 0, &stat) != 0 || !(stat.valid & ZIP_STAT_SIZE))
      fail("storage '" + s.key + "' has no member " + name);
    const std::uint64_t size = storage_bytes(s, s.numel, stat.size, "member " + name);
    if (size != stat.size)
      fail("storage '" + s.key + "' declares " + std::to_string(s.numel) + " " + s.type + " elements (" +
           std::to_string(size) + " bytes) but member " + name + " holds " + std::to_string(stat.size) + " bytes");
    s.bytes = member(name);
  }

  // A whole member, its claimed size checked against its compressed size before allocating.
  std::string member(const std::string& name) {
    zip* archive = archive_.get();
    zip_stat_t stat;
    zip_stat_init(&stat);
    if (zip_stat(archive, name.c_str(), 0, &stat) != 0 || !(stat.valid & ZIP_STAT_SIZE) ||
        !(stat.valid & ZIP_STAT_COMP_SIZE) || !(stat.valid & ZIP_STAT_COMP_METHOD))
      fail("cannot find member " + name + ": " + zip_strerror(archive));
    const bool stored = stat.comp_method == ZIP_CM_STORE;
    const zip_uint64_t limit = stored ? stat.comp_size : kMaxDeflateRatio * stat.comp_size + 1024;
    if (stat.size > kMaxMemberBytes || stat.size > limit)
      fail("member " + name + " claims " + std::to_string(stat.size) + " bytes from " + std::to_string(stat.comp_size) +
           (stored ? " stored" : " compressed") + " bytes: the archive is corrupt");
    std::unique_ptr<zip_file_t, int (*)(zip_file_t*)> file(zip_fopen_index(archive, stat.index, 0), zip_fclose);
    if (!file) fail("cannot open member " + name + ": " + zip_strerror(archive));
    std::string data(static_cast<std::size_t>(stat.size), '\0');
    zip_uint64_t done = 0;
    while (done < stat.size) {
      const zip_int64_t got = zip_fread(file.get(), data.data() + done, stat.size - done);
      if (got <= 0)
        fail("cannot read member " + name + " (" + (got < 0 ? zip_file_strerror(file.get()) : "it ends early") +
             "; the archive is truncated or corrupt)");
      done += static_cast<zip_uint64_t>(got);
    }
    char extra;  // one more read reaches the end, where libzip checks the CRC
    if (zip_fread(file.get(), &extra, 1) != 0)
      fail("member " + name + " fails its CRC check or is longer than recorded: the archive is corrupt");
    return data;
  }

  // ---- legacy format ----
  void read_legacy() {
    std::size_t pos = 0;
    PickleHooks none;
    const PickleValue* magic = unpickle(bytes_, pos, arena(), none, out_.source_ + " (magic number)");
    if (magic->kind != Kind::BigInt || magic->text != kLegacyMagic)
      fail("does not start with the legacy-format magic number (" + magic->describe() + ")");
    const PickleValue* protocol = unpickle(bytes_, pos, arena(), none, out_.source_ + " (protocol)");
    if (protocol->kind != Kind::Int || protocol->integer != kLegacyProtocol)
      fail("legacy protocol " + protocol->describe() + " is not " + std::to_string(kLegacyProtocol));
    const PickleValue* info = unpickle(bytes_, pos, arena(), none, out_.source_ + " (sys_info)");
    const PickleValue* little = info->find("little_endian");
    if (!little || little->kind != Kind::Bool || !little->integer)
      fail("its sys_info does not say little_endian=True; only little-endian files are supported");
    const PickleHooks h = hooks(true);
    out_.root_ = unpickle(bytes_, pos, arena(), h, out_.source_ + " (main pickle)");
    const PickleValue* keys = unpickle(bytes_, pos, arena(), none, out_.source_ + " (storage keys)");
    if (keys->kind != Kind::List) fail("its storage key record is " + keys->describe() + ", not a list");
    for (const PickleValue* key : keys->items) {
      const auto it = key->kind == Kind::String ? index_.find(key->text) : index_.end();
      if (it == index_.end()) fail("storage key " + key->describe() + " names no storage of the main pickle");
      TorchCheckpoint::Storage& s = out_.storages_[it->second];
      if (bytes_.size() - pos < 8) fail("truncated before the element count of storage '" + s.key + "'");
      const auto count = load_le<std::uint64_t>(bytes_.data() + pos);
      pos += 8;
      const std::uint64_t size = storage_bytes(s, count, bytes_.size() - pos, "the rest of the file");
      if (count != s.numel)
        fail("storage '" + s.key + "' holds " + std::to_string(count) +
             " elements but its tensors were declared over " + std::to_string(s.numel));
      s.bytes = bytes_.substr(pos, static_cast<std::size_t>(size));
      pos += static_cast<std::size_t>(size);
    }
    for (const TorchCheckpoint::Storage& s : out_.storages_)
      if (s.bytes.size() != s.numel * element_bytes(s)) fail("storage '" + s.key + "' has no data in the file");
  }

  TorchCheckpoint& out_;
  std::string bytes_;
  std::map<std::string, std::size_t> index_;  // storage key -> out_.storages_ index
  std::unique_ptr<zip, ZipCloser> archive_;    // zip format only
  std::string prefix_;                         // the zip's top folder, with its slash
};

HostTensor TorchCheckpoint::tensor(const PickleValue& v, const std::string& name) const {
  if (!is_tensor(v)) throw Error(source_ + ": '" + name + "' is " + v.describe() + ", not a tensor");
  const View& view = views_.at(static_cast<std::size_t>(v.integer));
  const Storage& s = storages_.at(view.storage);
  const StorageType type = storage_types().at(s.type);
  HostTensor t;
  t.name = name;
  t.shape = view.size;
  const std::int64_t n = shape_numel(view.size);
  const bool floating = type.element == Element::F32 || type.element == Element::F16 ||
                        type.element == Element::BF16 || type.element == Element::F64;
  t.dtype = floating ? DType::F32 : DType::I64;
  if (floating)
    t.values.reserve(static_cast<std::size_t>(n));
  else
    t.ints.reserve(static_cast<std::size_t>(n));
  // Walk the view in row-major order; check_view proved every index lies inside the storage.
  std::vector<std::int64_t> index(view.size.size(), 0);
  for (std::int64_t i = 0; i < n; ++i) {
    std::int64_t at = view.offset;
    for (std::size_t d = 0; d < index.size(); ++d) at += index[d] * view.stride[d];
    const char* p = s.bytes.data() + static_cast<std::size_t>(at) * type.bytes;
    switch (type.element) {
      case Element::F32: t.values.push_back(load_le<float>(p)); break;
      case Element::F16: t.values.push_back(static_cast<float>(load_le<Eigen::half>(p))); break;
      case Element::BF16: t.values.push_back(static_cast<float>(load_le<Eigen::bfloat16>(p))); break;
      case Element::F64: t.values.push_back(static_cast<float>(load_le<double>(p))); break;
      case Element::I64: t.ints.push_back(load_le<std::int64_t>(p)); break;
      case Element::I32: t.ints.push_back(load_le<std::int32_t>(p)); break;
      case Element::I16: t.ints.push_back(load_le<std::int16_t>(p)); break;
      case Element::I8: t.ints.push_back(load_le<std::int8_t>(p)); break;
      case Element::U8:
      case Element::Bool: t.ints.push_back(load_le<std::uint8_t>(p)); break;
    }
    for (std::size_t d = index.size(); d-- > 0;) {
      if (++index[d] < view.size[d]) break;
      index[d] = 0;
    }
  }
  return t;
}

TensorFile TorchCheckpoint::tensors(const PickleValue& dict) const {
  if (dict.kind != PickleValue::Kind::Dict)
    throw Error(source_ + ": a state_dict is expected, found " + dict.describe());
  TensorFile file;
  for (const auto& [key, value] : dict.entries) {
    if (key->kind != PickleValue::Kind::String)
      throw Error(source_ + ": a state_dict key is " + key->describe() + ", not a string");
    file.tensors.push_back(tensor(*value, key->text));
  }
  return file;
}

TorchCheckpoint read_torch_checkpoint_bytes(std::string bytes, const std::string& source) {
  TorchCheckpoint checkpoint;
  TorchCheckpointReader(checkpoint, std::move(bytes), source).read();
  return checkpoint;
}

TorchCheckpoint read_torch_checkpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open '" + path + "'");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw Error("cannot read '" + path + "'");
  return read_torch_checkpoint_bytes(std::move(bytes), "'" + path + "'");
}

}  // namespace rayonet

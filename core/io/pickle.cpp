#include "core/io/pickle.hpp"

#include <cstring>
#include <unordered_map>

#include "runtime/error.hpp"

namespace rayonet {

namespace {

using Kind = PickleValue::Kind;

class Machine {
 public:
  Machine(std::string_view data, std::size_t& pos, PickleArena& arena, const PickleHooks& hooks,
          const std::string& source)
      : data_(data), pos_(pos), arena_(arena), hooks_(hooks), source_(source) {}

  const PickleValue* run() {
    for (;;) {
      const std::size_t at = pos_;
      const auto op = static_cast<unsigned char>(take(1)[0]);
      if (op == '.') {  // STOP
        if (stack_.size() != 1 || !marks_.empty())
          fail(at, "STOP with " + std::to_string(stack_.size()) + " values on the stack (expected 1)");
        return stack_.back();
      }
      if (!push_literal(op) && !apply(op, at)) unsupported(op, at);
    }
  }

 private:
  // The opcodes that push a value of their own (numbers, strings, booleans, None, empty
  // containers); false for any other.
  bool push_literal(unsigned char op) {
    switch (op) {
      case ')':  // EMPTY_TUPLE
        push(arena_.make(Kind::Tuple));
        break;
      case '}':  // EMPTY_DICT
        push(arena_.make(Kind::Dict));
        break;
      case ']':  // EMPTY_LIST
        push(arena_.make(Kind::List));
        break;
      case 'J':  // BININT: signed 4 bytes
        push(integer(static_cast<std::int32_t>(static_cast<std::uint32_t>(fixed(4)))));
        break;
      case 'K':  // BININT1
        push(integer(static_cast<std::int64_t>(fixed(1))));
        break;
      case 'M':  // BININT2
        push(integer(static_cast<std::int64_t>(fixed(2))));
        break;
      case 0x8a: {  // LONG1: n little-endian two's complement bytes
        const std::string_view bytes = take(fixed(1));
        if (bytes.size() <= 8) {
          std::uint64_t u = 0;
          for (std::size_t i = 0; i < bytes.size(); ++i)
            u |= std::uint64_t{static_cast<unsigned char>(bytes[i])} << (8 * i);
          if (!bytes.empty() && bytes.size() < 8 && (static_cast<unsigned char>(bytes.back()) & 0x80))
            u |= ~std::uint64_t{0} << (8 * bytes.size());  // sign extension
          push(integer(static_cast<std::int64_t>(u)));
        } else {
          PickleValue* v = arena_.make(Kind::BigInt);
          v->text = std::string(bytes);
          push(v);
        }
        break;
      }
      case 'G': {  // BINFLOAT: big-endian IEEE double
        const std::string_view bytes = take(8);
        std::uint64_t bits = 0;
        for (const char c : bytes) bits = (bits << 8) | static_cast<unsigned char>(c);
        PickleValue* v = arena_.make(Kind::Float);
        std::memcpy(&v->real, &bits, sizeof bits);
        push(v);
        break;
      }
      case 'X': {  // BINUNICODE
        PickleValue* v = arena_.make(Kind::String);
        v->text = std::string(take(fixed(4)));
        push(v);
        break;
      }
      case 0x88:  // NEWTRUE
      case 0x89: {  // NEWFALSE
        PickleValue* v = arena_.make(Kind::Bool);
        v->integer = op == 0x88;
        push(v);
        break;
      }
      case 'N':  // NONE
        push(arena_.make(Kind::None));
        break;
      default:
        return false;
    }
    return true;
  }

  // The opcodes that work on the stack, the marks and the memo, and PROTO; false for any
  // other.
  bool apply(unsigned char op, std::size_t at) {
    switch (op) {
      case 0x80: {  // PROTO
        const auto protocol = static_cast<unsigned char>(take(1)[0]);
        if (protocol > 5) fail(at, "pickle protocol " + std::to_string(protocol) + " is unknown");
        break;
      }
      case 'c': {  // GLOBAL
        const std::string module = line(), name = line();
        const std::string global = module + "." + name;
        if (!hooks_.globals.count(global)) fail(at, "global '" + global + "' is not allowed");
        PickleValue* v = arena_.make(Kind::Global);
        v->text = global;
        push(v);
        break;
      }
      case 'Q': {  // BINPERSID
        PickleValue* pid = pop(at);
        if (!hooks_.persistent_load) fail(at, "persistent ids are not allowed here");
        push(hooks_.persistent_load(*pid));
        break;
      }
      case 'R': {  // REDUCE
        PickleValue* args = pop(at);
        PickleValue* callable = pop(at);
        if (callable->kind != Kind::Global) fail(at, "REDUCE of " + callable->describe() + " is not allowed");
        if (args->kind != Kind::Tuple) fail(at, "REDUCE of " + callable->text + " on " + args->describe());
        if (!hooks_.reduce) fail(at, "REDUCE of " + callable->text + " is not allowed");
        push(hooks_.reduce(*callable, *args));
        break;
      }
      case 'b': {  // BUILD: an OrderedDict's attribute state (state_dict._metadata), dropped
        pop(at);
        if (top(at)->kind != Kind::Dict) fail(at, "BUILD on " + top(at)->describe() + " is not allowed");
        break;
      }
      case '(':  // MARK
        marks_.push_back(stack_.size());
        break;
      case 't':  // TUPLE
        push(container(Kind::Tuple, pop_mark(at)));
        break;
      case 0x85:  // TUPLE1
      case 0x86:  // TUPLE2
      case 0x87: {  // TUPLE3
        const std::size_t n = op - 0x84u;
        if (stack_.size() < stack_floor() + n) fail(at, "TUPLE" + std::to_string(n) + " on a short stack");
        std::vector<PickleValue*> items(stack_.end() - static_cast<std::ptrdiff_t>(n), stack_.end());
        stack_.resize(stack_.size() - n);
        push(container(Kind::Tuple, items));
        break;
      }
      case 's': {  // SETITEM
        PickleValue* value = pop(at);
        PickleValue* key = pop(at);
        set_items(at, top(at), {key, value});
        break;
      }
      case 'u': {  // SETITEMS
        const std::vector<PickleValue*> items = pop_mark(at);
        if (items.size() % 2 != 0) fail(at, "SETITEMS with an odd number of values");
        set_items(at, top(at), items);
        break;
      }
      case 'a': {  // APPEND
        PickleValue* value = pop(at);
        append(at, top(at), {value});
        break;
      }
      case 'e': {  // APPENDS
        const std::vector<PickleValue*> items = pop_mark(at);
        append(at, top(at), items);
        break;
      }
      case 'q':  // BINPUT
        memo_[fixed(1)] = top(at);
        break;
      case 'r':  // LONG_BINPUT
        memo_[fixed(4)] = top(at);
        break;
      case 'h':  // BINGET
        push(memo_get(at, fixed(1)));
        break;
      case 'j':  // LONG_BINGET
        push(memo_get(at, fixed(4)));
        break;
      default:
        return false;
    }
    return true;
  }

  [[noreturn]] void unsupported(unsigned char op, std::size_t at) const {
    static const char hex[] = "0123456789abcdef";
    std::string name = "0x";
    name += hex[op >> 4];
    name += hex[op & 15];
    if (op >= 0x20 && op < 0x7f) name += std::string(" ('") + static_cast<char>(op) + "')";
    fail(at, "pickle opcode " + name + " is not supported");
  }

  [[noreturn]] void fail(std::size_t at, const std::string& problem) const {
    throw Error(source_ + ": " + problem + " (at byte " + std::to_string(at) + ")");
  }

  std::string_view take(std::uint64_t n) {
    if (n > data_.size() - pos_) fail(pos_, "the pickle is truncated");
    const std::string_view bytes = data_.substr(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return bytes;
  }

  // An unsigned little-endian integer of n bytes.
  std::uint64_t fixed(std::size_t n) {
    const std::string_view bytes = take(n);
    std::uint64_t u = 0;
    for (std::size_t i = 0; i < n; ++i) u |= std::uint64_t{static_cast<unsigned char>(bytes[i])} << (8 * i);
    return u;
  }

  // A GLOBAL argument: text up to a newline, at most 256 bytes.
  std::string line() {
    const std::size_t end = data_.find('\n', pos_);
    if (end == std::string_view::npos || end - pos_ > 256) fail(pos_, "a GLOBAL name is truncated or too long");
    std::string text(data_.substr(pos_, end - pos_));
    pos_ = end + 1;
    return text;
  }

  PickleValue* integer(std::int64_t i) {
    PickleValue* v = arena_.make(Kind::Int);
    v->integer = i;
    return v;
  }

  std::size_t stack_floor() const { return marks_.empty() ? 0 : marks_.back(); }
  void push(PickleValue* v) { stack_.push_back(v); }
  PickleValue* top(std::size_t at) const {
    if (stack_.size() <= stack_floor()) fail(at, "an opcode needs a value on an empty stack");
    return stack_.back();
  }
  PickleValue* pop(std::size_t at) {
    PickleValue* v = top(at);
    stack_.pop_back();
    return v;
  }
  std::vector<PickleValue*> pop_mark(std::size_t at) {
    if (marks_.empty()) fail(at, "an opcode needs a MARK and there is none");
    const std::size_t mark = marks_.back();
    marks_.pop_back();
    std::vector<PickleValue*> items(stack_.begin() + static_cast<std::ptrdiff_t>(mark), stack_.end());
    stack_.resize(mark);
    return items;
  }
  PickleValue* memo_get(std::size_t at, std::uint64_t index) const {
    const auto it = memo_.find(index);
    if (it == memo_.end()) fail(at, "memo entry " + std::to_string(index) + " was never stored");
    return it->second;
  }

  PickleValue* container(Kind kind, const std::vector<PickleValue*>& items) {
    PickleValue* v = arena_.make(kind);
    for (PickleValue* item : items) {
      v->items.push_back(item);
    }
    return v;
  }
  void set_items(std::size_t at, PickleValue* dict, const std::vector<PickleValue*>& items) {
    if (dict->kind != Kind::Dict) fail(at, "SETITEM on " + dict->describe());
    for (std::size_t i = 0; i + 1 < items.size(); i += 2) {
      dict->entries.emplace_back(items[i], items[i + 1]);
    }
  }
  void append(std::size_t at, PickleValue* list, const std::vector<PickleValue*>& items) {
    if (list->kind != Kind::List) fail(at, "APPEND on " + list->describe());
    for (PickleValue* item : items) {
      list->items.push_back(item);
    }
  }

  std::string_view data_;
  std::size_t& pos_;
  PickleArena& arena_;
  const PickleHooks& hooks_;
  const std::string& source_;
  std::vector<PickleValue*> stack_;
  std::vector<std::size_t> marks_;
  std::unordered_map<std::uint64_t, PickleValue*> memo_;
};

}  // namespace

const PickleValue* PickleValue::find(const std::string& key) const {
  if (kind != Kind::Dict) return nullptr;
  for (const auto& [k, v] : entries)
    if (k->kind == Kind::String && k->text == key) return v;
  return nullptr;
}

std::string PickleValue::describe() const {
  switch (kind) {
    case Kind::None: return "None";
    case Kind::Bool: return integer ? "True" : "False";
    case Kind::Int: return "int " + std::to_string(integer);
    case Kind::BigInt: return "an int of " + std::to_string(text.size()) + " bytes";
    case Kind::Float: return "float " + std::to_string(real);
    case Kind::String: return "str '" + text.substr(0, 64) + (text.size() > 64 ? "...'" : "'");
    case Kind::Tuple: return "a tuple of " + std::to_string(items.size());
    case Kind::List: return "a list of " + std::to_string(items.size());
    case Kind::Dict: return "a dict of " + std::to_string(entries.size());
    case Kind::Global: return text;
    case Kind::Opaque: return text;
  }
  return "?";
}

PickleValue* PickleArena::make(PickleValue::Kind kind) {
  values_.push_back(std::make_unique<PickleValue>());
  values_.back()->kind = kind;
  return values_.back().get();
}

const PickleValue* unpickle(std::string_view data, std::size_t& pos, PickleArena& arena, const PickleHooks& hooks,
                            const std::string& source) {
  if (pos > data.size()) throw Error(source + ": the pickle starts past the end of the data");
  return Machine(data, pos, arena, hooks, source).run();
}

}  // namespace rayonet

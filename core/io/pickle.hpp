// A restricted unpickler for Python pickles (protocol 2, what torch.save writes). It never
// executes anything: GLOBAL resolves only names the caller allows, REDUCE and persistent ids
// are handed to the caller, BUILD applies only to dicts (whose attribute state is dropped),
// and any other opcode is refused by name. Values live in a PickleArena and point at each
// other, so memo references and self-referencing containers need no ownership cycles.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace rayonet {

struct PickleValue {
  enum class Kind { None, Bool, Int, BigInt, Float, String, Tuple, List, Dict, Global, Opaque };
  Kind kind = Kind::None;
  std::int64_t integer = 0;  // Bool, Int; Opaque: the caller's index for the object it built
  double real = 0;           // Float
  // String: its UTF-8; BigInt: little-endian two's complement bytes (LONG1 over 8 bytes);
  // Global: "module.name"; Opaque: the caller's tag.
  std::string text;
  std::vector<const PickleValue*> items;                                   // Tuple, List
  std::vector<std::pair<const PickleValue*, const PickleValue*>> entries;  // Dict, in insertion order

  // The entry of a dict under the string `key`; nullptr when absent or not a dict.
  const PickleValue* find(const std::string& key) const;
  // A short description for error messages: "int 3", "str 'model'", "tuple of 5", "torch.FloatStorage".
  std::string describe() const;
};

class PickleArena {
 public:
  PickleValue* make(PickleValue::Kind kind);

 private:
  std::vector<std::unique_ptr<PickleValue>> values_;
};

struct PickleHooks {
  std::set<std::string> globals;  // the "module.name" GLOBAL may name; any other is an Error
  // BINPERSID: the object a persistent id stands for. Unset: persistent ids are refused.
  std::function<PickleValue*(const PickleValue& pid)> persistent_load;
  // REDUCE of an allowed global on an argument tuple. Unset: every REDUCE is refused.
  std::function<PickleValue*(const PickleValue& callable, const PickleValue& args)> reduce;
};

// Reads one pickle from data[pos] to its STOP opcode and returns its object; `pos` ends past
// the STOP. `source` (e.g. "'model_best.pt' data.pkl") starts every Error message.
const PickleValue* unpickle(std::string_view data, std::size_t& pos, PickleArena& arena, const PickleHooks& hooks,
                            const std::string& source);

}  // namespace rayonet

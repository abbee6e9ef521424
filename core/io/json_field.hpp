// One field of a config read from its JSON object into the member that holds it: the one
// reader of the model and train configs' keys, whatever the member's type.
#pragma once

#include <array>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>

#include "core/io/json_integer.hpp"
#include "runtime/error.hpp"

namespace rayonet {

// value = object[key] when present: integers through json_integer (which refuses what the
// type cannot hold), floating-point numbers as nlohmann reads them.
template <class T>
void read_json_field(const nlohmann::json& object, const char* key, T& value) {
  if constexpr (std::is_integral_v<T>)
    value = json_integer(object, key, value);
  else
    value = object.value(key, value);
}

// An array of exactly N integers.
template <class T, std::size_t N>
void read_json_field(const nlohmann::json& object, const char* key, std::array<T, N>& value) {
  if (!object.contains(key)) return;
  const std::string what = std::string("'") + key + "'";
  const nlohmann::json& items = object[key];
  if (!items.is_array() || items.size() != N)
    throw Error(what + " must be an array of " + std::to_string(N) + " integers");
  for (std::size_t k = 0; k < N; ++k) value[k] = json_integer<T>(items[k], what);
}

}  // namespace rayonet

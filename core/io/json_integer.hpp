// Integers read from JSON files (configs, dataset meta.json): nlohmann's get<int>() casts
// whatever number it finds, so 1e300 becomes undefined behaviour and 2^40 silently wraps;
// readers take theirs through json_integer, which refuses both.
#pragma once

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "runtime/error.hpp"

namespace rayonet {

// `value` as T; Error naming `what` unless it is a JSON integer that T holds.
template <class T>
T json_integer(const nlohmann::json& value, const std::string& what) {
  bool fits = false;
  if (value.is_number_unsigned())
    fits = value.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<T>::max());
  else if (value.is_number_integer())  // negative
    fits = std::numeric_limits<T>::is_signed &&
           value.get<std::int64_t>() >= static_cast<std::int64_t>(std::numeric_limits<T>::min());
  if (!fits)
    throw Error(what + " must be an integer in [" + std::to_string(std::numeric_limits<T>::min()) + ", " +
                std::to_string(std::numeric_limits<T>::max()) + "], got " + value.dump());
  return value.get<T>();
}

// object[key] as T when present, else `fallback`.
template <class T>
T json_integer(const nlohmann::json& object, const char* key, T fallback) {
  return object.contains(key) ? json_integer<T>(object[key], std::string("'") + key + "'") : fallback;
}

}  // namespace rayonet

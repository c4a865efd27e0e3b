#pragma once
// Names of enumerators from a table of (value, name) pairs, both ways: the one lookup behind every
// to_string / *_from_string of capwatch's enums.

#include <optional>
#include <string_view>

namespace capwatch {

/// The name of `value` in `table` (pairs of value and name), or `fallback` when it has none.
template <typename Table, typename E>
std::string_view name_of(const Table& table, E value, std::string_view fallback = "?") {
  for (const auto& [v, n] : table) {
    if (v == value) return n;
  }
  return fallback;
}

/// The value named `name` in `table`, or nullopt.
template <typename E, typename Table>
std::optional<E> value_of(const Table& table, std::string_view name) {
  for (const auto& [v, n] : table) {
    if (n == name) return v;
  }
  return std::nullopt;
}

}  // namespace capwatch

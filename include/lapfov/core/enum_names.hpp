#pragma once
// Names of the small enums of the project (modes, states, statuses), one table per enum: the
// enum's values must be 0..N-1 in declaration order and the table list their names in that order.
//
//   const char* to_string(Mode m) noexcept { return core::enum_name(m, kModeNames); }
//   Mode parse_mode(const std::string& s) { return core::enum_parse<Mode>(s, kModeNames, "--mode");
//   }
#include <cstddef>
#include <stdexcept>
#include <string>

namespace lapfov::core {

/// The name of `e`; "?" for a value outside the table.
template <typename E, std::size_t N>
constexpr const char* enum_name(E e, const char* const (&names)[N]) noexcept {
  const auto i = static_cast<std::size_t>(e);
  return i < N ? names[i] : "?";
}

/// The value named `s`; throws std::invalid_argument "WHAT must be a|b|c, got 's'" otherwise.
template <typename E, std::size_t N>
E enum_parse(const std::string& s, const char* const (&names)[N], const std::string& what) {
  std::string choices;
  for (std::size_t i = 0; i < N; ++i) {
    if (s == names[i]) return static_cast<E>(i);
    choices += (i ? "|" : "") + std::string(names[i]);
  }
  throw std::invalid_argument(what + " must be " + choices + ", got '" + s + "'");
}

}  // namespace lapfov::core

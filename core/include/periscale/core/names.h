#pragma once
// One table per enumeration maps each value to the name a user types. The parameter
// declarations (`Patterns::Selection(table.allowed())`), the parsers (`table.parse`) and the
// writers (`table.name`) all read the same table, so an allowed string is spelled in one place.
#include "periscale/core/errors.h"

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace periscale {

template <class E> struct Named {
  E value;
  std::string_view name;
};

template <class E, std::size_t N> struct NameTable {
  std::array<Named<E>, N> entries;

  // The user's name of `e`; "?" for a value outside the table (a programming error).
  std::string name(E e) const {
    for (const auto& n : entries)
      if (n.value == e) return std::string(n.name);
    return "?";
  }
  std::optional<E> find(std::string_view s) const {
    for (const auto& n : entries)
      if (n.name == s) return n.value;
    return std::nullopt;
  }
  // The value named `s`, else InvalidParameter naming `parameter` and the allowed names.
  E parse(const std::string& s, const std::string& parameter) const {
    if (auto e = find(s)) return *e;
    throw InvalidParameter(parameter, s, allowed());
  }
  // "a|b|c": deal.II's Patterns::Selection syntax and our error messages alike.
  std::string allowed() const {
    std::string s;
    for (const auto& n : entries) {
      if (!s.empty()) s += '|';
      s += n.name;
    }
    return s;
  }
};

} // namespace periscale

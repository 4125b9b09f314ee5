#pragma once
// What the problem section's two files share (problem_declarations.cc declares the sections,
// problem_parameters.cc reads them): the kinds of named section and their names.
#include <string>
#include <vector>

namespace periscale::workflows::problem_detail {

// the kinds of named section, in the order of problem/'s lists
struct NamedKind {
  const char* list;   // entry of problem/
  const char* prefix; // section "prefix: NAME"
};
inline constexpr NamedKind kinds[] = {{"bodies", "body"},
                                      {"shapes", "shape"},
                                      {"boundary_conditions", "boundary"},
                                      {"cracks", "crack"},
                                      {"probes", "probe"}};

std::string section(const char* prefix, const std::string& name); // "prefix: name"
// The names of one list, checked: distinct, letters, digits and underscores (they become
// section names and CSV column names).
std::vector<std::string> names_of(const std::string& value, const std::string& entry);

} // namespace periscale::workflows::problem_detail

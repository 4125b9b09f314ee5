#pragma once
// Internal to periscale_workflow_common: the text of parameter errors (deal.II's messages made
// one line, short and in periscale's form), shared by parameter_input.cc.
#include <exception>
#include <string>

namespace periscale::workflows::detail {

std::string trim(const std::string& s);
// The message part of a deal.II exception, without its stack trace block.
std::string dealii_message(const std::exception& e);
// deal.II's pattern text as the range the run reports elsewhere: "[Double 0...MAX_DOUBLE
// (inclusive)]" -> "[0, inf)", lists as "a list of values in [a, b]"; other patterns (selections)
// as deal.II writes them.
std::string readable_pattern(const std::string& p);
// A deal.II "does not match the given pattern" message as periscale's own: "invalid value 'V'
// for parameter 'P'; allowed: R [set at WHERE]"; empty if m is another message.
std::string pattern_error(const std::string& m, const std::string& parameter,
                          const std::string& where);
// One line, at most 60 printable characters of each <...> quote (a file name stays whole).
std::string short_excerpts(const std::string& m);

} // namespace periscale::workflows::detail

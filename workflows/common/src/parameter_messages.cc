// The text of parameter errors: deal.II's messages made one line, short, and in periscale's
// form ("invalid value 'V' for parameter 'P'; allowed: R [set at WHERE]").
#include "parameter_messages.h"

#include <deal.II/base/exceptions.h>

#include <cctype>
#include <filesystem>
#include <regex>
#include <sstream>

namespace periscale::workflows::detail {

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

// The message part of a deal.II exception, without its stack trace block.
std::string dealii_message(const std::exception& e) {
  if (auto* d = dynamic_cast<const dealii::ExceptionBase*>(&e)) {
    std::ostringstream os;
    d->print_info(os);
    return trim(os.str());
  }
  return e.what();
}

// deal.II's pattern text as the range the run reports elsewhere: "[Double 0...MAX_DOUBLE
// (inclusive)]" -> "[0, inf)", "[Integer range 1...2147483647 (inclusive)]" -> "[1, inf)";
// other patterns (selections, lists) as deal.II writes them.
std::string readable_pattern(const std::string& p) {
  static const std::regex range(
      R"(\[(Double|Integer)(?: range)? (\S+)\.\.\.(\S+) \(inclusive\)\])");
  static const std::regex list(
      R"(\[List of <(.*)> of length (\d+)\.\.\.(\d+) \(inclusive\)(.*)\])");
  std::smatch m;
  if (std::regex_match(p, m, list)) {
    const bool open = m[3] == "4294967295";
    const std::string n = open ? (m[2] == "0" || m[2] == "1" ? "" : " of at least " + m[2].str())
                          : m[2] == m[3] ? " of " + m[2].str()
                                         : " of " + m[2].str() + " to " + m[3].str();
    return "a list" + n + " of values in " + readable_pattern(m[1]);
  }
  if (!std::regex_match(p, m, range)) return p;
  auto end = [](const std::string& x, bool low) {
    if (x == "MAX_DOUBLE" || x == "2147483647") return std::string(low ? "-inf" : "inf");
    if (x == "-MAX_DOUBLE" || x == "-2147483648") return std::string("-inf");
    return x;
  };
  const std::string lo = end(m[2], true), hi = end(m[3], false);
  return (lo == "-inf" ? "(" : "[") + lo + ", " + hi + (hi == "inf" ? ")" : "]");
}

// A deal.II "does not match the given pattern" message as periscale's own: "invalid value 'V'
// for parameter 'P'; allowed: R [set at WHERE]"; empty if m is another message.
std::string pattern_error(const std::string& m, const std::string& parameter,
                          const std::string& where) {
  static const std::regex mismatch(R"(The string <(.*)> does not match the given pattern <(.*)>)");
  std::smatch r;
  if (!std::regex_search(m, r, mismatch)) return "";
  std::string out = "invalid value '";
  out.append(r[1]).append("' for parameter '").append(parameter).append("'; allowed: ");
  out.append(readable_pattern(r[2])).append(" [set at ").append(where).append("]");
  return out;
}

// deal.II quotes input in <...>: at most 60 printable characters of each quote reach the
// message (a binary or foreign file never floods the terminal or shows more than a glimpse).
static bool printable(char c) { // ASCII printable, or a byte of a UTF-8 sequence
  return std::isprint(static_cast<unsigned char>(c)) || static_cast<unsigned char>(c) >= 0x80;
}
std::string short_excerpts(const std::string& m) {
  std::string o;
  std::size_t i = 0;
  while (i < m.size()) {
    const auto a = m.find('<', i);
    const auto b = a == std::string::npos ? a : m.find('>', a);
    if (b == std::string::npos) break;
    o += m.substr(i, a - i + 1);
    std::string inner;
    for (char c : m.substr(a + 1, b - a - 1)) inner.push_back(printable(c) ? c : '?');
    std::error_code ec;
    const bool path = std::filesystem::exists(inner, ec); // a file name stays whole
    o += inner.size() > 60 && !path ? inner.substr(0, 57) + "..." : inner;
    o += '>';
    i = b + 1;
  }
  o += m.substr(i);
  // one line (a message under mpirun must not interleave), runs of blanks as one space
  std::string clean;
  for (char c : o) {
    const char d = c == '\n' || c == '\t' || c == '\r' ? ' ' : printable(c) ? c : '?';
    if (d == ' ' && !clean.empty() && clean.back() == ' ') continue;
    clean.push_back(d);
  }
  return clean;
}

} // namespace periscale::workflows::detail

// Parameter input of every workflow (App::parse and its messages): the command line, .prm and
// .json files (ordinary keys, arrays as lists, checked includes), --help and
// --print-parameters, unknown names with the nearest declared one, and where each value came
// from (FILE:LINE, --set or default) for errors.
#include "periscale/workflows/app.h"

#include "parameter_messages.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"

#include <deal.II/base/exceptions.h>
#include <deal.II/base/utilities.h>

#include <boost/property_tree/json_parser.hpp>
#include <boost/property_tree/ptree.hpp>

#include <mpi.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <regex>
#include <set>
#include <sstream>

namespace periscale::workflows {

using detail::dealii_message;
using detail::pattern_error;
using detail::readable_pattern;
using detail::short_excerpts;
using detail::trim;

namespace {
void print_usage(const std::string& name, const std::string& description) {
  std::cout << name << " — " << description << "\n\n"
            << "usage: " << name
            << " [file.prm|file.json] [--set section/key=value ...] [--output DIR]\n"
            << "       [--print-parameters [prm|json]] [--version] [--help]\n"
            << "  file.prm|.json  parameter file (deal.II ParameterHandler format; JSON with "
               "ordinary keys)\n"
            << "  --set s/k=v     override one parameter (repeatable; applied after the file)\n"
            << "  --output DIR    output folder (default results/" << name << ")\n"
            << "  --print-parameters [prm|json]\n"
            << "                  write the complete parameter file (defaults, then the file and\n"
            << "                  --set values) to stdout, and exit: PRM with documentation,\n"
            << "                  JSON as plain {\"section\": {\"key\": \"value\"}} to edit\n"
            << "  --version       revision, build, ISA and dependency versions, and exit\n\n"
            << "Parameters (value = default; allowed values; documentation):\n\n";
}
// --help: every entry with its default, its allowed values and its documentation. deal.II's
// PRM style omits the allowed values and its Description style the defaults, so the listing is
// rendered from its JSON output, which has all three.
void print_entries(const boost::property_tree::ptree& t, int depth) {
  const std::string indent(std::size_t(2 * depth), ' ');
  for (const auto& [raw, child] : t) {
    const std::string key = raw;
    if (child.count("value")) {
      const std::string doc = child.get<std::string>("documentation", "");
      if (!doc.empty()) std::cout << indent << "# " << doc << "\n";
      std::cout << indent << "# allowed: " << child.get<std::string>("pattern_description", "")
                << "\n"
                << indent << "set " << key << " = " << child.get<std::string>("default_value", "")
                << "\n\n";
    }
  }
  for (const auto& [raw, child] : t)
    if (!child.count("value") && !child.empty()) {
      std::cout << indent << "subsection " << raw << "\n";
      print_entries(child, depth + 1);
      std::cout << indent << "end\n\n";
    }
}
void print_help_listing(const dealii::ParameterHandler& prm) {
  std::ostringstream js;
  prm.print_parameters(js, dealii::ParameterHandler::JSON);
  std::istringstream in(plain_json_keys(js.str()));
  boost::property_tree::ptree t;
  boost::property_tree::read_json(in, t);
  print_entries(t, 0);
}
// Edit distance (insertions, deletions, substitutions) for "did you mean".
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}
void collect_paths(const boost::property_tree::ptree& t, const std::string& prefix,
                   std::set<std::string>& entries, std::set<std::string>& sections) {
  for (const auto& [key, child] : t) {
    const std::string path = prefix.empty() ? key : prefix + "/" + key;
    if (child.count("value")) {
      entries.insert(path);
    } else if (!child.empty()) {
      sections.insert(path);
      collect_paths(child, path, entries, sections);
    }
  }
}
} // namespace

void App::require_declared(const std::string& path, const std::string& where,
                           bool section_allowed) const {
  if (declared_entries_.empty()) {
    std::ostringstream js;
    prm.print_parameters(js, dealii::ParameterHandler::JSON);
    std::istringstream in(plain_json_keys(js.str()));
    boost::property_tree::ptree t;
    boost::property_tree::read_json(in, t);
    collect_paths(t, "", declared_entries_, declared_sections_);
  }
  if (declared_entries_.count(path) || (section_allowed && declared_sections_.count(path))) return;
  // the closest declared name, of the whole path or of the key alone (a key in the wrong
  // section); only when it is close enough to be the one meant
  const std::string key = path.substr(path.rfind('/') + 1);
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const auto& e : declared_entries_) {
    const std::string ekey = e.substr(e.rfind('/') + 1);
    const std::size_t d = std::min(edit_distance(path, e), edit_distance(key, ekey) + 1);
    if (d < best_d) best_d = d, best = e;
  }
  if (section_allowed) // a misspelt section of a JSON file
    for (const auto& e : declared_sections_)
      if (const std::size_t d = edit_distance(path, e); d < best_d) best_d = d, best = e;
  std::string msg = where + ": unknown parameter '" + path + "'";
  if (best_d <= std::max<std::size_t>(2, key.size() / 3)) msg += "; did you mean '" + best + "'?";
  const auto slash = path.rfind('/');
  const std::string section = slash == std::string::npos ? "" : path.substr(0, slash);
  std::string list;
  std::size_t listed = 0;
  for (const auto& e : declared_entries_)
    if (e.rfind('/') != std::string::npos && e.substr(0, e.rfind('/')) == section) {
      if (listed++ < 12) list += (list.empty() ? "" : ", ") + e.substr(e.rfind('/') + 1);
    }
  if (listed > 12) list += ", ...";
  if (!section.empty() && declared_sections_.count(section))
    msg += " (section " + section + " has: " + list + ")";
  else {
    std::string tops;
    for (const auto& sec : declared_sections_)
      if (sec.find('/') == std::string::npos) tops += (tops.empty() ? "" : ", ") + sec;
    msg += " (the sections are: " + tops + ")";
  }
  throw std::runtime_error(msg + "; --help lists every parameter");
}

namespace {
// deal.II stores entry names mangled (every character outside [A-Za-z0-9] -> _XX, hex) and its
// JSON reader expects them so: "n_realizations" must be written "n_5frealizations". Users write
// ordinary keys; a key already in mangled form is kept. A key is taken as mangled only when
// every '_' starts an escape of a printable ASCII character that deal.II escapes (not a letter or
// digit): "contact_factor" holds "_fa", which would decode to byte 0xfa, so it is ordinary.
bool is_mangled(const std::string& k) {
  for (std::size_t i = 0; i < k.size(); ++i) {
    const char c = k[i];
    if (std::isalnum(static_cast<unsigned char>(c))) continue;
    if (c != '_' || i + 2 >= k.size() || !std::isxdigit(static_cast<unsigned char>(k[i + 1])) ||
        !std::isxdigit(static_cast<unsigned char>(k[i + 2])))
      return false;
    const int code = std::stoi(k.substr(i + 1, 2), nullptr, 16);
    if (code < 0x20 || code > 0x7e || std::isalnum(code)) return false;
    i += 2;
  }
  return true;
}
std::string mangle(const std::string& k) {
  static const char hex[] = "0123456789abcdef";
  std::string o;
  for (char c : k) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      o.push_back(c);
    } else {
      o.push_back('_');
      o.push_back(hex[static_cast<unsigned char>(c) >> 4]);
      o.push_back(hex[static_cast<unsigned char>(c) & 15]);
    }
  }
  return o;
}
std::string demangle(const std::string& k) {
  std::string o;
  for (std::size_t i = 0; i < k.size(); ++i) {
    if (k[i] == '_' && i + 2 < k.size() && std::isxdigit(static_cast<unsigned char>(k[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(k[i + 2]))) {
      o.push_back(char(std::stoi(k.substr(i + 1, 2), nullptr, 16)));
      i += 2;
    } else {
      o.push_back(k[i]);
    }
  }
  return o;
}
// Keys of deal.II's own JSON entry objects ({"value": ..., "documentation": ...}).
bool reserved_json_key(const std::string& k) {
  return k == "value" || k == "default_value" || k == "documentation" || k == "pattern" ||
         k == "pattern_description" || k == "actions";
}
} // namespace

// deal.II writes JSON with mangled keys ("n_5frealizations"); users read and edit ordinary ones.
// Only object keys are translated, never values (documentation text stays as written).
std::string plain_json_keys(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '"') {
      out.push_back(text[i]);
      continue;
    }
    std::size_t j = i + 1;
    while (j < text.size() && text[j] != '"') j += text[j] == '\\' ? 2 : 1;
    std::size_t k = j + 1;
    while (k < text.size() && std::isspace(static_cast<unsigned char>(text[k]))) ++k;
    const std::string str = text.substr(i + 1, j - i - 1);
    const bool key = k < text.size() && text[k] == ':';
    out += '"' + (key && !reserved_json_key(str) && is_mangled(str) ? demangle(str) : str) + '"';
    i = j;
  }
  return out;
}

// Rewrites the keys of a JSON parameter file into deal.II's mangled form and records the line
// of every entry (by its ordinary path) for error messages.
std::string App::normalize_json(const std::string& text, const std::string& file) {
  std::string out;
  out.reserve(text.size() + 64);
  std::vector<std::string> stack; // ordinary keys of the enclosing objects
  std::vector<bool> keyed_object; // whether each open '{' was opened by a key
  std::string last_key;
  int line = 1;
  // a scalar value of the entry last_key names (for messages that quote the value)
  auto record_value = [&](const std::string& value) {
    std::string path;
    for (auto& s : stack) path += s + "/";
    const std::string param =
        last_key == "value" ? path.substr(0, path.empty() ? 0 : path.size() - 1) : path + last_key;
    json_values_.push_back({value, param, file + ":" + std::to_string(line)});
  };
  {
    const auto first = text.find_first_not_of(" \t\r\n");
    if (first == std::string::npos || text[first] != '{')
      throw std::runtime_error("a JSON parameter file is one object {\"section\": "
                               "{\"key\": value, ...}, ...} at the top level" +
                               (first == std::string::npos
                                    ? std::string(" (the file is empty)")
                                    : std::string(" (it starts with '") + text[first] + "')"));
  }
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') ++line;
    if (c == '[') {
      // A JSON array is a list value: [1e-6, 2e-6] -> "1e-6, 2e-6", which the entry's pattern
      // then checks (a scalar entry names itself and its pattern). Nested arrays and objects
      // fit no entry. (test workflow.cli.json_arrays)
      std::string path;
      for (auto& s : stack) path += s + "/";
      const bool value_field = last_key == "value";
      if (last_key.empty() || (value_field && stack.empty()))
        throw std::runtime_error("line " + std::to_string(line) +
                                 ": a JSON array outside any parameter (arrays are the values "
                                 "of list parameters: \"key\": [1, 2])");
      const std::string param = value_field ? path.substr(0, path.size() - 1) : path + last_key;
      std::vector<std::string> items;
      std::string item;
      bool quoted = false;
      std::size_t j = i + 1;
      for (; j < text.size() && text[j] != ']'; ++j) {
        const char d = text[j];
        if (d == '\n') ++line;
        if (d == '"') {
          quoted = true;
          for (++j; j < text.size() && text[j] != '"'; ++j) {
            if (text[j] == '\\' && j + 1 < text.size()) ++j;
            item.push_back(text[j]);
          }
        } else if (d == '[' || d == '{') {
          throw std::runtime_error("line " + std::to_string(line) + ": parameter '" + param +
                                   "': expected a value or a list of numbers or strings, got a "
                                   "nested JSON " +
                                   (d == '[' ? "array" : "object"));
        } else if (d == ',') {
          items.push_back(quoted ? item : trim(item));
          item.clear();
          quoted = false;
        } else if (!quoted) {
          item.push_back(d);
        }
      }
      if (j >= text.size())
        throw std::runtime_error("line " + std::to_string(line) + ": parameter '" + param +
                                 "': the JSON array is not closed");
      if (quoted || !trim(item).empty()) items.push_back(quoted ? item : trim(item));
      std::string joined;
      for (std::size_t k = 0; k < items.size(); ++k) joined += (k ? ", " : "") + items[k];
      out += json_string(joined);
      json_values_.push_back({joined, param, file + ":" + std::to_string(line)});
      last_key.clear();
      i = j;
      continue;
    }
    if (c == '"') {
      std::size_t j = i + 1;
      std::string str;
      while (j < text.size() && text[j] != '"') {
        if (text[j] == '\\' && j + 1 < text.size()) str.push_back(text[j++]);
        if (text[j] == '\n') ++line;
        str.push_back(text[j++]);
      }
      std::size_t k = j + 1;
      while (k < text.size() && std::isspace(static_cast<unsigned char>(text[k]))) ++k;
      const bool is_key = k < text.size() && text[k] == ':';
      if (is_key) {
        const bool entry_field = reserved_json_key(str);
        const std::string plain = entry_field || !is_mangled(str) ? str : demangle(str);
        std::string path;
        for (auto& s : stack) path += s + "/";
        if (entry_field) {
          if (str == "value" && !stack.empty())
            origins_[path.substr(0, path.size() - 1)] = file + ":" + std::to_string(line);
        } else {
          origins_[path + plain] = file + ":" + std::to_string(line);
        }
        last_key = plain;
        out += '"' + (entry_field ? str : mangle(plain)) + '"';
      } else {
        out += text.substr(i, j - i + 1);
        if (!last_key.empty()) record_value(str);
        last_key.clear();
      }
      i = j;
      continue;
    }
    if (!last_key.empty() &&
        (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.')) {
      // a number or literal value (-2, 1e5, true): recorded like a string value, so that a
      // pattern error names its entry and line
      std::size_t j = i;
      while (j < text.size() && !std::strchr(",}] \t\r\n", text[j])) ++j;
      const std::string literal = text.substr(i, j - i);
      out += literal;
      record_value(literal);
      last_key.clear();
      i = j - 1;
      continue;
    }
    if (c == '{') {
      const bool by_key = !last_key.empty();
      keyed_object.push_back(by_key);
      if (by_key) stack.push_back(last_key);
      last_key.clear();
    } else if (c == '}') {
      if (!keyed_object.empty()) {
        if (keyed_object.back() && !stack.empty()) stack.pop_back();
        keyed_object.pop_back();
      }
    } else if (c == ',') {
      last_key.clear();
    }
    out.push_back(c);
  }
  return out;
}

namespace {
// An included file is read by deal.II, whose errors quote the offending line: a file that is
// not a parameter file (`include /etc/passwd`) would have its first line printed. So every
// included file is checked first, and an error names the file and line number only, never its
// content (test workflow.cli.include_of_a_non_parameter_file).
void check_included_file(const std::string& from, int line, const std::string& file, int depth);

// Every line of a .prm file is a parameter-file line; an error names the line, never its content
// (a file that is not a parameter file, e.g. /etc/passwd given by mistake, is not shown).
void check_parameter_lines(const std::string& file, const std::string& where, int depth) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(where + "cannot be read");
  std::string l;
  int no = 0;
  while (std::getline(in, l)) {
    ++no;
    // a line ending in a backslash continues on the next (deal.II joins them)
    for (std::string more; !l.empty() && l.back() == '\\' && std::getline(in, more); ++no)
      l = l.substr(0, l.size() - 1) + more;
    const std::string t = trim(l.substr(0, l.find('#')));
    if (t.empty() || t == "end" || t.rfind("subsection ", 0) == 0 ||
        (t.rfind("set ", 0) == 0 && t.find('=') != std::string::npos))
      continue;
    if (t.rfind("include ", 0) == 0) {
      check_included_file(file, no, trim(t.substr(8)), depth + 1);
      continue;
    }
    throw std::runtime_error(where + "not a parameter file: its line " + std::to_string(no) +
                             " is none of 'set KEY = VALUE', 'subsection NAME', 'end', "
                             "'include FILE' or a comment (its content is not shown)");
  }
}

void check_included_file(const std::string& from, int line, const std::string& file, int depth) {
  const std::string where = from + ":" + std::to_string(line) + ": include " + file + ": ";
  if (depth > 8) throw std::runtime_error(where + "includes nested deeper than 8 (a loop?)");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw std::runtime_error(where + "not a regular file");
  check_parameter_lines(file, where, depth);
}
} // namespace

void App::index_input_file(const std::string& file) {
  check_parameter_lines(file, file + ": ", 0);
  std::ifstream in(file);
  std::vector<std::string> stack;
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    const std::string t = trim(line.substr(0, line.find('#')));
    if (t.rfind("subsection ", 0) == 0) {
      stack.push_back(trim(t.substr(11)));
    } else if (t == "end") {
      if (!stack.empty()) stack.pop_back();
    } else if (t.rfind("set ", 0) == 0) {
      const auto eq = t.find('=');
      std::string path;
      for (auto& s : stack) path += s + "/";
      origins_[path + trim(t.substr(4, eq - 4))] = file + ":" + std::to_string(no);
    }
  }
}

bool App::parse(int argc, char** argv,
                const std::function<void(dealii::ParameterHandler&)>& declare) {
  declare(prm);
  std::vector<std::pair<std::string, std::string>> sets; // path, value
  std::string output = "results/" + name_;
  std::string print_format; // --print-parameters: "prm" or "json"
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      print_usage(name_, description_);
      print_help_listing(prm);
      std::cout << named_sections_help;
      return false;
    } else if (a == "--version") {
      std::cout << version_text(name_);
      return false;
    } else if (a == "--print-parameters") {
      print_format = "prm";
      if (i + 1 < argc && (std::string(argv[i + 1]) == "prm" || std::string(argv[i + 1]) == "json"))
        print_format = argv[++i];
    } else if (a == "--set") {
      if (i + 1 >= argc) throw std::runtime_error("--set needs an argument section/key=value");
      const std::string kv = argv[++i];
      const auto eq = kv.find('=');
      if (eq == std::string::npos)
        throw std::runtime_error("--set " + kv + ": expected section/key=value");
      sets.emplace_back(trim(kv.substr(0, eq)), trim(kv.substr(eq + 1)));
    } else if (a == "--output") {
      if (i + 1 >= argc) throw std::runtime_error("--output needs a folder");
      output = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      throw std::runtime_error("unknown option " + a + " (see --help)");
    } else {
      if (!input_file_.empty()) throw std::runtime_error("more than one parameter file given");
      input_file_ = a;
    }
  }
  if (declare_named) first_pass(declare, sets);
  if (!input_file_.empty()) {
    if (!std::filesystem::exists(input_file_))
      throw std::runtime_error("parameter file " + input_file_ + " does not exist");
    if (!std::filesystem::is_regular_file(input_file_))
      throw std::runtime_error("parameter file " + input_file_ +
                               " is not a regular file (a directory?); give a .prm or .json file");
    const bool json = input_is_json();
    try {
      if (json) {
        std::istringstream normalized(read_normalized_json());
        for (const auto& [path, where] : origins_) require_declared(path, where, true);
        prm.parse_input_from_json(normalized, false);
      } else {
        index_input_file(input_file_);
        for (const auto& [path, where] : origins_) require_declared(path, where, false);
        prm.parse_input(input_file_, "", false, false);
      }
    } catch (const std::exception& e) {
      std::string m = json ? demangle_message(dealii_message(e)) : dealii_message(e);
      // deal.II's JSON reader names the value, not the entry, of a value that does not match
      // its pattern: name the entries that hold it, with their lines
      const auto a = m.find("The string <");
      const auto b = a == std::string::npos ? a : m.find('>', a + 12);
      if (json && b != std::string::npos) {
        const std::string v = m.substr(a + 12, b - a - 12);
        std::vector<const JsonValue*> who;
        for (const auto& jv : json_values_)
          if (jv.value == v) who.push_back(&jv);
        if (who.size() == 1) { // one entry holds it: the message of every other bad value
          const std::string own = pattern_error(m, who[0]->parameter, who[0]->where);
          if (!own.empty()) throw std::runtime_error(short_excerpts(own));
        }
        std::string names;
        for (const auto* jv : who)
          names += (names.empty() ? "" : ", ") + jv->parameter + " (" + jv->where + ")";
        if (!names.empty()) m = "parameter " + names + ": " + m;
      }
      // a .prm value: "Line <L> of file <F>: The entry value V for the entry named E does not
      // match the given pattern: P" -> the entry's full name and the range
      static const std::regex prm_mismatch(
          R"(Line <(\d+)> of file <(.*?)>: The entry value (.*) for the entry named (.*) does not )"
          R"(match the given pattern: (.*))");
      std::smatch r;
      const std::string flat = short_excerpts(m); // (one line)
      if (!json && std::regex_search(flat, r, prm_mismatch)) {
        const std::string where = std::string(r[2]) + ":" + std::string(r[1]);
        for (const auto& [path, origin] : origins_) {
          const std::string entry = "/" + r[4].str();
          const bool named = path == r[4].str() ||
                             (path.size() > entry.size() &&
                              path.compare(path.size() - entry.size(), entry.size(), entry) == 0);
          if (origin == where && named)
            throw std::runtime_error(short_excerpts(
                "invalid value '" + trim(r[3]) + "' for parameter '" + path +
                "'; allowed: " + readable_pattern(trim(r[5])) + " [set at " + where + "]"));
        }
      }
      throw std::runtime_error("in parameter file " + input_file_ + ": " + short_excerpts(m));
    }
  }
  for (const auto& [path, value] : sets) {
    std::vector<std::string> parts;
    std::stringstream ss(path);
    for (std::string p; std::getline(ss, p, '/');) parts.push_back(trim(p));
    if (parts.empty() ||
        std::any_of(parts.begin(), parts.end(), [](const std::string& p) { return p.empty(); }))
      throw std::runtime_error("--set " + path + "=" + value +
                               " (command line): the key is empty or has an empty section name; "
                               "expected section/key=value (see --help for the parameter names)");
    std::string joined;
    for (const auto& p : parts) joined += (joined.empty() ? "" : "/") + p;
    require_declared(joined, "--set " + path + "=" + value + " (command line)", false);
    try {
      for (std::size_t k = 0; k + 1 < parts.size(); ++k) prm.enter_subsection(parts[k]);
      prm.set(parts.back(), value);
      for (std::size_t k = 0; k + 1 < parts.size(); ++k) prm.leave_subsection();
    } catch (const std::exception& e) {
      const std::string where = "--set " + path + "=" + value + " (command line)";
      const std::string own = pattern_error(dealii_message(e), joined, where);
      throw std::runtime_error(own.empty() ? where + ": " + dealii_message(e)
                                           : short_excerpts(own));
    }
    origins_[path] = "--set (command line)";
  }
  if (!print_format.empty()) {
    // the file to edit: every parameter with its documentation, as resolved so far (nothing
    // is validated beyond the patterns, no folder is created)
    if (print_format == "json") {
      // plain {"section": {"key": "value"}}: what a user edits and feeds back (deal.II's form
      // repeats default, pattern and documentation per entry; --help has those)
      std::ostringstream js;
      prm.print_parameters(js, dealii::ParameterHandler::JSON);
      std::istringstream in(plain_json_keys(js.str()));
      boost::property_tree::ptree verbose;
      boost::property_tree::read_json(in, verbose);
      std::function<boost::property_tree::ptree(const boost::property_tree::ptree&)> plain =
          [&](const boost::property_tree::ptree& t) {
            boost::property_tree::ptree o;
            for (const auto& [key, child] : t) {
              if (child.count("value"))
                o.put_child(boost::property_tree::ptree::path_type(key, '\0'),
                            boost::property_tree::ptree(child.get<std::string>("value")));
              else if (!child.empty())
                o.put_child(boost::property_tree::ptree::path_type(key, '\0'), plain(child));
            }
            return o;
          };
      boost::property_tree::write_json(std::cout, plain(verbose), true);
    } else {
      prm.print_parameters(std::cout, dealii::ParameterHandler::PRM);
    }
    return false;
  }
  output_dir_ = output;
  std::filesystem::create_directories(output_dir_);
  lock_output_folder();
  // Temporaries of writers killed before their rename would stay forever: this run holds the
  // folder, so those of dead processes on this host go (test workflow.impact.stale_temporaries).
  int initialized = 0, rank = 0;
  MPI_Initialized(&initialized);
  if (initialized) MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0)
    for (const auto& f : h5::remove_stale_temporaries(output_dir_.string()))
      std::cerr << "[" << name_ << "] note: removed " << f
                << ", the temporary file of a writer that no longer runs" << std::endl;
  started_ = std::filesystem::file_time_type::clock::now();
  return true;
}

std::string App::demangle_message(const std::string& m) {
  std::string o;
  std::size_t i = 0;
  while (i < m.size()) {
    const auto a = m.find('<', i);
    if (a == std::string::npos) break;
    const auto b = m.find('>', a);
    if (b == std::string::npos) break;
    o += m.substr(i, a - i + 1);
    const std::string inner = m.substr(a + 1, b - a - 1);
    o += is_mangled(inner) ? demangle(inner) : inner;
    o += '>';
    i = b + 1;
  }
  return o + m.substr(i);
}

std::string App::origin(const std::string& path) const {
  auto it = origins_.find(path);
  return it == origins_.end() ? "default" : it->second;
}

std::string App::explain(const std::exception& e) const {
  if (auto* p = dynamic_cast<const InvalidParameter*>(&e)) {
    if (p->sources().empty())
      return std::string(p->what()) + " [set at " + origin(p->parameter()) + "]";
    std::string o = p->what();
    // a derived value: the parameters it follows from that the user set, with their values
    // (test workflow.impact.derived_step_names_the_parameter_set)
    std::vector<std::string> set;
    for (const auto& src : p->sources()) {
      const bool any_section = src.rfind("*/", 0) == 0;
      for (const auto& [path, from] : origins_) {
        const bool match = any_section ? path.size() > src.size() - 1 &&
                                             path.compare(path.size() - (src.size() - 1),
                                                          src.size() - 1, src.substr(1)) == 0
                                       : path == src;
        if (match) set.push_back(path + " = " + value_of(path) + " [" + from + "]");
      }
    }
    o += "; " + p->parameter() + " follows from ";
    std::string list;
    for (const auto& src : p->sources()) list += (list.empty() ? "" : ", ") + src;
    o += list;
    if (set.empty()) return o + " (all at their defaults)";
    o += "; of these you set: ";
    for (std::size_t k = 0; k < set.size(); ++k) o += (k ? ", " : "") + set[k];
    return o;
  }
  return dealii_message(e);
}

std::string App::value_of(const std::string& path) const {
  std::vector<std::string> parts;
  std::stringstream ss(path);
  for (std::string q; std::getline(ss, q, '/');) parts.push_back(q);
  if (parts.empty()) return "";
  auto& h = const_cast<dealii::ParameterHandler&>(prm); // enter/leave only: no value changes
  std::size_t entered = 0;
  std::string v;
  try {
    for (; entered + 1 < parts.size(); ++entered) h.enter_subsection(parts[entered]);
    v = h.get(parts.back());
  } catch (...) {
    v = "?";
  }
  for (; entered > 0; --entered) h.leave_subsection();
  return v;
}

std::string App::resolved_parameters() const {
  std::ostringstream os;
  prm.print_parameters(os, dealii::ParameterHandler::ShortPRM);
  return os.str();
}

} // namespace periscale::workflows

// App::first_pass (and the input file's JSON text, which both passes read): the lenient first
// reading of a parameter file whose lists name the sections that follow (App::declare_named).
// Nothing here reports an error: whatever does not parse keeps its default, and the second pass,
// with every section declared, says what is wrong.
#include "periscale/workflows/app.h"

#include <filesystem>
#include <fstream>
#include <sstream>

namespace periscale::workflows {

bool App::input_is_json() const {
  return input_file_.size() > 5 && input_file_.substr(input_file_.size() - 5) == ".json";
}

std::string App::read_normalized_json() {
  std::ifstream in(input_file_);
  std::stringstream text;
  text << in.rdbuf();
  return normalize_json(text.str(), input_file_);
}

void App::first_pass(const std::function<void(dealii::ParameterHandler&)>& declare,
                     const std::vector<std::pair<std::string, std::string>>& sets) {
  dealii::ParameterHandler listed;
  declare(listed);
  if (!input_file_.empty() && std::filesystem::is_regular_file(input_file_)) {
    const bool json = input_is_json();
    // normalize_json records origins and values for the messages: the second pass does that
    const auto origins = origins_;
    const auto values = json_values_;
    try {
      if (json) {
        std::istringstream normalized(read_normalized_json());
        listed.parse_input_from_json(normalized, true);
      } else {
        listed.parse_input(input_file_, "", true, false);
      }
    } catch (const std::exception&) {
    }
    origins_ = origins;
    json_values_ = values;
  }
  for (const auto& [path, value] : sets) {
    std::vector<std::string> parts;
    std::stringstream ss(path);
    for (std::string p; std::getline(ss, p, '/');) parts.push_back(p);
    if (parts.size() < 2) continue;
    std::size_t entered = 0;
    try {
      for (; entered + 1 < parts.size(); ++entered) listed.enter_subsection(parts[entered]);
      listed.set(parts.back(), value);
    } catch (const std::exception&) {
    }
    for (std::size_t k = 0; k < entered; ++k) listed.leave_subsection();
  }
  declare_named(prm, listed);
}

} // namespace periscale::workflows

#pragma once
// Error type shared by all periscale libraries: a bad input names the parameter, its value and
// the allowed range. Workflows add the file and line the value came from.
#include <stdexcept>
#include <string>
#include <vector>

namespace periscale {

class InvalidParameter : public std::invalid_argument {
public:
  InvalidParameter(std::string parameter, std::string value, std::string allowed,
                   std::string detail = {});
  const std::string& parameter() const { return parameter_; }
  const std::string& value() const { return value_; }
  const std::string& allowed() const { return allowed_; }
  const std::string& detail() const { return detail_; }
  // The same error under the caller's name of the parameter (e.g. "marginal/sd" as parsed
  // inside subsection custom_field -> "custom_field/marginal/sd").
  InvalidParameter renamed(std::string parameter) const {
    InvalidParameter e(std::move(parameter), value_, allowed_, detail_);
    e.derived_from_ = derived_from_;
    return e;
  }
  // A derived value (a time step, a step count) names the parameters it follows from, so that
  // the workflow can say which of them the user set ("*/density": every section's density).
  InvalidParameter derived_from(std::vector<std::string> parameters) && {
    derived_from_ = std::move(parameters);
    return std::move(*this);
  }
  const std::vector<std::string>& sources() const { return derived_from_; }

private:
  std::string parameter_, value_, allowed_, detail_;
  std::vector<std::string> derived_from_;
};

// Throws InvalidParameter unless lo <= x <= hi (open ends with the *_open flags).
void require_in_range(const std::string& parameter, double x, double lo, double hi,
                      bool lo_open = false, bool hi_open = false);

std::string format_double(double x);

} // namespace periscale

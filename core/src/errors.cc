#include "periscale/core/errors.h"

#include <cmath>
#include <sstream>

namespace periscale {

namespace {
std::string compose(const std::string& p, const std::string& v, const std::string& a,
                    const std::string& d) {
  // Appends, not operator+ chains of a literal and a string: GCC 12 at -O2 warns falsely
  // (-Wrestrict) on those. The same reason stands behind the appends and streams elsewhere.
  std::string s;
  s.append("invalid value '").append(v).append("' for parameter '").append(p);
  s.append("'; allowed: ").append(a);
  if (!d.empty()) s.append(" (").append(d).append(")");
  return s;
}
} // namespace

InvalidParameter::InvalidParameter(std::string parameter, std::string value, std::string allowed,
                                   std::string detail)
    : std::invalid_argument(compose(parameter, value, allowed, detail)),
      parameter_(std::move(parameter)), value_(std::move(value)), allowed_(std::move(allowed)),
      detail_(std::move(detail)) {}

std::string format_double(double x) {
  std::ostringstream os;
  os.precision(10);
  os << x;
  return os.str();
}

void require_in_range(const std::string& parameter, double x, double lo, double hi, bool lo_open,
                      bool hi_open) {
  const bool ok = std::isfinite(x) && (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  if (ok) return;
  auto bound = [](double b) {
    return std::isinf(b) ? std::string(b > 0 ? "inf" : "-inf") : format_double(b);
  };
  std::string allowed(lo_open ? "(" : "[");
  allowed.append(bound(lo)).append(", ").append(bound(hi)).append(hi_open ? ")" : "]");
  throw InvalidParameter(parameter, format_double(x), allowed);
}

} // namespace periscale

// Applied loads (applied_loads.h): tractions and body forces with their work.
#include "periscale/peridynamics/applied_loads.h"

#include "periscale/core/errors.h"

#include <cmath>

namespace periscale::peridynamics {

double AppliedLoad::node_force(int a, double t, double h) const {
  const double measure = kind == LoadKind::traction ? h * h : h * h * h; // face share, volume
  return value[std::size_t(a)] * measure * time_function.value(t);
}

void AppliedLoad::validate(const std::string& where) const {
  peridynamics::validate(region, where + "/region");
  for (double v : value)
    if (!std::isfinite(v) || std::abs(v) > 1e15)
      throw InvalidParameter(where + "/prescribed", format_double(v),
                             "finite components, |value| <= 1e15 (Pa or N/m^3)");
  time_function.validate(where + "/time_function");
}

void Loads::add(const AppliedLoad& l) {
  l.validate(l.name);
  loads_.push_back(l);
}

void Loads::add_accelerations(double t, double h, double* ax, double* ay, double* az) const {
  for (const auto& e : entries_) {
    const AppliedLoad& l = loads_[e.load];
    ax[e.accel] += l.node_force(0, t, h) * e.inverse_mass;
    ay[e.accel] += l.node_force(1, t, h) * e.inverse_mass;
    az[e.accel] += l.node_force(2, t, h) * e.inverse_mass;
  }
}

void Loads::save_start(const double* px, const double* py, const double* pz) {
  for (auto& e : entries_) e.x0 = {px[e.slot], py[e.slot], pz[e.slot]};
}

void Loads::finish_step(const double* px, const double* py, const double* pz, double t0, double t1,
                        double h) {
  for (auto& e : entries_) {
    const AppliedLoad& l = loads_[e.load];
    const double dx[3] = {px[e.slot] - e.x0[0], py[e.slot] - e.x0[1], pz[e.slot] - e.x0[2]};
    for (int a = 0; a < 3; ++a)
      e.work += 0.5 * (l.node_force(a, t0, h) + l.node_force(a, t1, h)) * dx[a];
  }
}

} // namespace periscale::peridynamics

#include "periscale/peridynamics/boundary_conditions.h"

#include "periscale/core/errors.h"

#include <algorithm>
#include <cmath>

namespace periscale::peridynamics {

namespace {
// index of the table interval [times[k], times[k + 1]) holding t (times has >= 2 entries)
std::size_t interval(const std::vector<double>& times, double t) {
  const auto it = std::upper_bound(times.begin(), times.end(), t);
  const std::size_t k = std::size_t(it - times.begin());
  return std::min(std::max<std::size_t>(k, 1), times.size() - 1) - 1;
}
} // namespace

double TimeFunction::value(double t) const {
  switch (kind) {
  case TimeFunctionKind::constant:
    return 1.;
  case TimeFunctionKind::ramp:
    if (t <= t0) return 0.;
    if (t >= t1) return 1.;
    return (t - t0) / (t1 - t0);
  case TimeFunctionKind::table: {
    if (t <= times.front()) return values.front();
    if (t >= times.back()) return values.back();
    const std::size_t k = interval(times, t);
    const double s = (t - times[k]) / (times[k + 1] - times[k]);
    return values[k] + s * (values[k + 1] - values[k]);
  }
  }
  return 0.;
}

double TimeFunction::rate(double t) const {
  switch (kind) {
  case TimeFunctionKind::constant:
    return 0.;
  case TimeFunctionKind::ramp:
    return t >= t0 && t < t1 ? 1. / (t1 - t0) : 0.;
  case TimeFunctionKind::table: {
    if (t < times.front() || t >= times.back()) return 0.;
    const std::size_t k = interval(times, t);
    return (values[k + 1] - values[k]) / (times[k + 1] - times[k]);
  }
  }
  return 0.;
}

double TimeFunction::integral(double t) const {
  switch (kind) {
  case TimeFunctionKind::constant:
    return t;
  case TimeFunctionKind::ramp: {
    if (t <= t0) return 0.;
    if (t <= t1) return 0.5 * (t - t0) * (t - t0) / (t1 - t0);
    return 0.5 * (t1 - t0) + (t - t1);
  }
  case TimeFunctionKind::table: {
    // trapezoids from 0 (the end values held outside the table)
    auto f = [&](double s) { return value(s); };
    std::vector<double> knots{0.};
    for (double x : times)
      if (x > 0. && x < t) knots.push_back(x);
    knots.push_back(t);
    double sum = 0.;
    for (std::size_t k = 0; k + 1 < knots.size(); ++k)
      sum += 0.5 * (f(knots[k]) + f(knots[k + 1])) * (knots[k + 1] - knots[k]);
    return sum;
  }
  }
  return 0.;
}

void TimeFunction::validate(const std::string& where) const {
  if (kind == TimeFunctionKind::ramp) {
    require_in_range(where + "/ramp_start", t0, 0., 1.);
    if (!(t1 > t0) || !std::isfinite(t1))
      throw InvalidParameter(where + "/ramp_end", format_double(t1),
                             "> ramp_start = " + format_double(t0) + " s");
  }
  if (kind == TimeFunctionKind::table) {
    if (times.size() < 2 || times.size() != values.size())
      throw InvalidParameter(where + "/table",
                             std::to_string(times.size()) + " times, " +
                                 std::to_string(values.size()) + " values",
                             ">= 2 (time, value) rows");
    for (std::size_t k = 0; k < times.size(); ++k) {
      if (!std::isfinite(times[k]) || !std::isfinite(values[k]) || std::abs(values[k]) > 1e6)
        throw InvalidParameter(where + "/table", "row " + std::to_string(k + 1),
                               "finite times and values (|value| <= 1e6)");
      if (k && !(times[k] > times[k - 1]))
        throw InvalidParameter(where + "/table", "row " + std::to_string(k + 1),
                               "strictly increasing times");
    }
  }
}

double PrescribedMotion::displacement(int a, double t) const {
  return kind == PrescribedKind::displacement ? value[std::size_t(a)] * time_function.value(t)
                                              : value[std::size_t(a)] * time_function.integral(t);
}
double PrescribedMotion::velocity(int a, double t) const {
  return kind == PrescribedKind::displacement ? value[std::size_t(a)] * time_function.rate(t)
                                              : value[std::size_t(a)] * time_function.value(t);
}

void PrescribedMotion::validate(const std::string& where) const {
  peridynamics::validate(region, where + "/region");
  for (int a = 0; a < 3; ++a)
    require_in_range(where + (kind == PrescribedKind::velocity ? "/velocity" : "/displacement"),
                     value[std::size_t(a)], kind == PrescribedKind::velocity ? -2e4 : -1.,
                     kind == PrescribedKind::velocity ? 2e4 : 1.);
  if (!constrained[0] && !constrained[1] && !constrained[2])
    throw InvalidParameter(where + "/components", "none", "at least one of x, y, z");
  time_function.validate(where);
}

void Boundaries::add(const PrescribedMotion& c) {
  c.validate(c.name);
  conditions_.push_back(c);
}

std::size_t Boundaries::count(std::size_t condition) const {
  return std::size_t(std::count_if(entries_.begin(), entries_.end(),
                                   [&](const Entry& e) { return e.condition == condition; }));
}

void Boundaries::save_start(const Arrays& k) {
  for (auto& e : entries_) {
    e.x0 = {k.px[e.slot], k.py[e.slot], k.pz[e.slot]};
    e.v0 = {k.vx[e.slot], k.vy[e.slot], k.vz[e.slot]};
    e.a0 = {k.ax[e.accel], k.ay[e.accel], k.az[e.accel]};
  }
}

// The drift moved every node by dt times its half-step velocity; a constrained component moves
// instead by the prescribed displacement's increment, so the node follows it exactly.
void Boundaries::impose_half_step(const Arrays& k, double t0, double t1, double dt) {
  double* p[3] = {k.px, k.py, k.pz};
  double* v[3] = {k.vx, k.vy, k.vz};
  for (auto& e : entries_) {
    const PrescribedMotion& c = conditions_[e.condition];
    for (int a = 0; a < 3; ++a) {
      if (!c.constrained[std::size_t(a)]) continue;
      const double vh = (c.displacement(a, t1) - c.displacement(a, t0)) / dt;
      v[a][e.slot] = vh;
      p[a][e.slot] = e.x0[std::size_t(a)] + dt * vh;
    }
  }
}

// The reaction is what the condition adds to the internal force over the step: m (v1 - v0) / dt
// - m (a0 + a1) / 2 per constrained component (velocity Verlet's kick with the forces of both
// ends); its work over the step is reaction . v_half dt.
void Boundaries::finish_step(const Arrays& k, double t0, double t1, double dt) {
  double* v[3] = {k.vx, k.vy, k.vz};
  const double* acc[3] = {k.ax, k.ay, k.az};
  for (auto& e : entries_) {
    const PrescribedMotion& c = conditions_[e.condition];
    for (int a = 0; a < 3; ++a) {
      const std::size_t q = std::size_t(a);
      if (!c.constrained[q]) {
        e.reaction[q] = 0.;
        continue;
      }
      const double vh = (c.displacement(a, t1) - c.displacement(a, t0)) / dt;
      const double v1 = c.velocity(a, t1);
      e.reaction[q] = e.mass * ((v1 - e.v0[q]) / dt - 0.5 * (e.a0[q] + acc[a][e.accel]));
      e.work[q] += e.reaction[q] * vh * dt;
      v[a][e.slot] = v1;
    }
  }
}

} // namespace periscale::peridynamics

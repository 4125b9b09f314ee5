#include "periscale/peridynamics/impact_run.h"

#include "periscale/randomfields/errors.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace periscale::peridynamics {

void ImpactProblem::validate() const {
  options.validate();
  if (target_body >= bodies.size())
    throw InvalidParameter("impact/target_body", std::to_string(target_body),
                           "< " + std::to_string(bodies.size()));
  require_in_range("impact/speed", speed, 0., 2e4, true);
  require_in_range("solver/end_time", end_time, 0., 1., true);
  require_in_range("tracers/threshold_fraction", threshold_fraction, 0., 1., true);
  require_in_range("tracers/fit_to", fit_to, fit_from, 1., true);
  require_in_range("output/history_samples", double(history_samples), 1., 1e6);
}

MidplaneLayout midplane_layout(const System& s, std::size_t target) {
  const auto& cb = s.bodies().at(target);
  const double h = s.options().spacing;
  const double zc = cb.origin[2] + double(cb.n[2] / 2) * h;
  MidplaneLayout m;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.active(i) && std::abs(s.rz[i] - zc) < 0.5 * h) {
      m.x.push_back(s.rx[i]);
      m.y.push_back(s.ry[i]);
      m.body.push_back(s.body_of(i));
      m.node.push_back(i);
    }
  return m;
}

ImpactResult run_impact(const ImpactProblem& p, const std::function<void(System&)>& prepare) {
  p.validate();
  const auto t0 = std::chrono::steady_clock::now();
  System sys(p.bodies, p.options);
  if (prepare) prepare(sys);
  sys.finalize();
  // an integer number of steps ends exactly at end_time (same end time for any safety factor)
  const std::size_t total = std::size_t(std::ceil(p.end_time / sys.dt() - 1e-9));
  sys.set_time_step(p.end_time / double(total));

  const auto& cb = sys.bodies()[p.target_body];
  const double h = p.options.spacing, Lx = double(cb.n[0]) * h;
  std::vector<std::size_t> line; // centre line of the column, along x
  for (std::size_t ix = 0; ix < cb.n[0]; ++ix)
    line.push_back(cb.first + (ix * cb.n[1] + cb.n[1] / 2) * cb.n[2] + cb.n[2] / 2);
  Tracers tracers(sys, line);
  const std::size_t nq = line.size();
  const std::array<std::size_t, 4> probe{nq / 4, nq / 2, 3 * nq / 4, nq - 1};
  const auto mid = midplane_layout(sys, p.target_body);
  const auto initial_labels = fragment_labels(sys);
  const auto P0 = sys.momentum();
  const double E0 = sys.energies().total();

  ImpactResult r;
  auto record_history = [&] {
    r.history_time.push_back(sys.time());
    for (auto q : probe) r.history_vx.push_back(sys.vx[line[q]]);
  };
  auto record_field = [&] {
    r.field_times.push_back(sys.time());
    for (auto i : mid.node) {
      r.midplane_speed.push_back(
          float(std::sqrt(sys.vx[i] * sys.vx[i] + sys.vy[i] * sys.vy[i] + sys.vz[i] * sys.vz[i])));
      r.midplane_x.push_back(float(sys.px[i]));
      r.midplane_y.push_back(float(sys.py[i]));
    }
  };
  std::vector<double> ftimes;
  for (double t : p.field_times)
    if (t <= p.end_time * (1 + 1e-12)) ftimes.push_back(t);
  std::sort(ftimes.begin(), ftimes.end());
  std::size_t next_field = 0, next_hist = 1;
  tracers.record(sys);
  record_history();
  while (next_field < ftimes.size() && ftimes[next_field] <= 0.5 * sys.dt()) {
    record_field();
    ++next_field;
  }
  const double dt = sys.dt();
  for (std::size_t n = 1; n <= total; ++n) {
    sys.step();
    tracers.record(sys);
    while (next_hist <= p.history_samples &&
           sys.time() >= double(next_hist) * p.end_time / double(p.history_samples) - 0.5 * dt) {
      record_history();
      ++next_hist;
    }
    while (next_field < ftimes.size() && sys.time() >= ftimes[next_field] - 0.5 * dt) {
      record_field();
      ++next_field;
    }
  }
  r.fit = fit_wave_speed(tracers, p.threshold_fraction * p.speed, p.fit_from * Lx, p.fit_to * Lx);
  r.final_speed.resize(sys.size());
  for (std::size_t i = 0; i < sys.size(); ++i)
    r.final_speed[i] =
        float(std::sqrt(sys.vx[i] * sys.vx[i] + sys.vy[i] * sys.vy[i] + sys.vz[i] * sys.vz[i]));
  const auto damage = sys.damage();
  for (auto i : mid.node) r.final_damage_midplane.push_back(float(damage[i]));
  double dsum = 0.;
  for (std::size_t i = cb.first; i < cb.first + cb.size(); ++i) dsum += damage[i];
  r.column_damage = dsum / double(cb.size());
  r.spall = detect_spall(sys, initial_labels, int(p.target_body),
                         cb.origin[0] + (double(cb.n[0]) - 1.5) * h);
  r.steps = sys.steps_done();
  r.nodes = sys.size();
  r.half_bonds = sys.half_bonds();
  r.dt = sys.dt();
  const auto P1 = sys.momentum();
  const double pn = std::max(std::abs(P0[0]), 1e-300);
  r.momentum_error = std::sqrt(std::pow(P1[0] - P0[0], 2) + std::pow(P1[1] - P0[1], 2) +
                               std::pow(P1[2] - P0[2], 2)) /
                     pn;
  r.energy_change = E0 > 0 ? (sys.energies().total() - E0) / E0 : 0.;
  r.state_hash = sys.state_hash();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

} // namespace periscale::peridynamics

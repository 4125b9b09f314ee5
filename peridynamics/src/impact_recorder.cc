#include "impact_recorder.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace periscale::peridynamics::detail {

ImpactRecorder::ImpactRecorder(System& sys, const ImpactProblem& p, const ImpactObserver& obs,
                               ImpactResult& r)
    : sys_(sys), p_(p), obs_(obs), r_(r) {
  const auto& cb = sys.bodies()[p.target_body];
  for (std::size_t ix = 0; ix < cb.n[0]; ++ix)
    line_.push_back(cb.first + (ix * cb.n[1] + cb.n[1] / 2) * cb.n[2] + cb.n[2] / 2);
  r.tracers = Tracers(sys, line_);
  r.section_arrivals =
      SectionArrivals(sys, int(p.target_body), p.section_threshold_fraction * p.speed);
  const std::size_t nq = line_.size();
  probe_ = {nq / 4, nq / 2, 3 * nq / 4, nq - 1};
  mid_ = midplane_layout(sys, p.target_body);
  initial_labels_ = owned_fragment_labels(sys); // of the rank's own nodes
  // damage present at t = 0 (joints) is not spall: the damage-plane criterion sees only the
  // damage the run adds (a 0 mm joint in the rear half was reported as a spall plane); of the
  // rank's own nodes only (damage_plane sums each slab on its owner): nothing gathered
  initial_damage_ = sys.owned_damage();
  initial_momentum_ = sys.momentum();
  r.initial_energy = sys.energies().total();
  for (double t : p.field_times)
    if (t <= p.end_time * (1 + 1e-12)) field_times_.push_back(t);
  std::sort(field_times_.begin(), field_times_.end());
}

std::vector<double> ImpactRecorder::added_damage() const {
  auto d = sys_.owned_damage();
  for (std::size_t i = 0; i < d.size(); ++i) d[i] -= initial_damage_[i];
  return d;
}

// (domain decomposition: the probes are shared every step; damage_plane() is collective and
// needs only each rank's own nodes)
void ImpactRecorder::record_history() {
  r_.history_time.push_back(sys_.time());
  for (auto q : probe_) r_.history_vx.push_back(sys_.velocity(line_[q])[0]); // (shared)
  if (!std::isfinite(r_.damage_plane_time) &&
      damage_plane(sys_, added_damage(), int(p_.target_body), p_.spall_damage_threshold).found)
    r_.damage_plane_time = sys_.time();
}

void ImpactRecorder::sample_energy() { // energies() and momentum() are collective
  const auto E = sys_.energies();
  const auto P = sys_.momentum();
  r_.energy_samples.insert(r_.energy_samples.end(), {sys_.time(), E.kinetic, E.elastic, E.contact,
                                                     E.total(), P[0], P[1], P[2]});
  // growth beyond round-off and the boundary conditions' work means the integration is unstable
  if (r_.initial_energy > 0 &&
      E.total() - E.boundary_work > r_.initial_energy * (1. + p_.max_energy_growth)) {
    std::ostringstream os;
    os << "unstable run: total energy grew by " << 100. * (E.total() / r_.initial_energy - 1.)
       << " % (limit solver/max_energy_growth = " << 100. * p_.max_energy_growth << " %) at step "
       << sys_.steps_done() << " (t = " << sys_.time() << " s) with dt = " << sys_.dt()
       << " s. Reduce solver/safety_factor (now " << p_.options.safety_factor
       << ") or contact/max_travel_fraction (now " << p_.options.contact.max_travel_fraction
       << ").";
    throw std::runtime_error(os.str());
  }
}

// (domain decomposition: the mid-plane nodes are shared, rear_ejection and the field observer
// work on each rank's own nodes; no rank gathers every node's state)
void ImpactRecorder::record_field(std::size_t index) {
  sys_.share_nodes(mid_.node);
  r_.field_times.push_back(sys_.time());
  for (auto i : mid_.node) {
    const auto x = sys_.position(i), v = sys_.velocity(i);
    r_.midplane_speed.push_back(float(std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])));
    r_.midplane_x.push_back(float(x[0]));
    r_.midplane_y.push_back(float(x[1]));
  }
  r_.rear_ejection.push_back(
      rear_ejection(sys_, int(p_.target_body), p_.spall_rear_fraction, p_.spall_speed_excess));
  if (!std::isfinite(r_.ejection_time) && r_.rear_ejection.back().ejecting())
    r_.ejection_time = sys_.time();
  if (obs_.field) obs_.field(sys_, index);
}

void ImpactRecorder::begin(bool resumed) {
  next_field_ = r_.field_times.size();
  next_history_ = r_.history_time.size();
  sys_.share_nodes(line_); // the tracers' positions and velocities on every rank (every step)
  if (resumed) return;
  r_.tracers.record(sys_);
  r_.section_arrivals.record(sys_);
  record_history();
  next_history_ = 1;
  sample_energy();
  while (next_field_ < field_times_.size() && field_times_[next_field_] <= 0.5 * sys_.dt()) {
    record_field(next_field_);
    ++next_field_;
  }
}

std::vector<std::size_t> ImpactRecorder::shared_nodes() const {
  std::vector<std::size_t> shared = line_;
  if (obs_.step_nodes)
    for (auto i : obs_.step_nodes(sys_)) shared.push_back(i);
  return shared;
}

void ImpactRecorder::record_step(std::size_t total_steps) {
  const double dt = sys_.dt();
  r_.tracers.record(sys_);
  r_.section_arrivals.record(sys_); // collective
  const std::size_t n = sys_.steps_done();
  while (next_history_ <= p_.history_samples &&
         sys_.time() >=
             double(next_history_) * p_.end_time / double(p_.history_samples) - 0.5 * dt) {
    record_history();
    ++next_history_;
  }
  while (next_field_ < field_times_.size() && sys_.time() >= field_times_[next_field_] - 0.5 * dt) {
    record_field(next_field_);
    ++next_field_;
  }
  if (n % p_.energy_interval == 0 || n == total_steps) sample_energy();
  if (obs_.step) obs_.step(sys_);
}

// The end of the run gathers no per-node state: every measurement below works on each rank's
// own nodes (collective, the one-rank values bit for bit); only final_speed is gathered, on the
// domain's rank 0, which writes the results.
void ImpactRecorder::finish() {
  const auto& cb = sys_.bodies()[p_.target_body];
  const double h = p_.options.spacing, Lx = double(cb.n[0]) * h, dt = sys_.dt();
  const double thr = p_.threshold_fraction * p_.speed;
  r_.fit = fit_wave_speed(r_.tracers, thr, p_.fit_from * Lx, p_.fit_to * Lx);
  r_.section_fit = fit_arrivals(r_.section_arrivals.reference_x(), r_.section_arrivals.times(),
                                p_.fit_from * Lx, p_.fit_to * Lx, dt); // recorded every step
  if (std::isfinite(p_.joint_x)) {
    const double w = p_.joint_half_width_x;
    r_.fit_before_joint = fit_wave_speed(r_.tracers, thr, p_.fit_from * Lx, p_.joint_x - w);
    r_.fit_across_joint = fit_wave_speed(r_.tracers, thr, p_.joint_x + w, p_.fit_to * Lx);
  }
  const auto own = sys_.owned_nodes();
  {
    std::vector<float> mine(own[1] - own[0]);
    for (std::size_t i = own[0]; i < own[1]; ++i) {
      const auto v = sys_.velocity(i);
      mine[i - own[0]] = float(std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
    }
    // owned ranges are consecutive in rank order: every node's on rank 0
    r_.final_speed = sys_.domain().gather(mine, 0);
  }
  const auto damage = sys_.owned_damage();
  for (auto i : mid_.node) // from its owner; the other ranks add exact zeros (damage >= 0)
    r_.final_damage_midplane.push_back(i >= own[0] && i < own[1] ? float(damage[i - own[0]]) : 0.f);
  sys_.domain().sum_of_exclusive(r_.final_damage_midplane.data(), r_.final_damage_midplane.size());
  double dsum = 0.; // the column's nodes in index order, passed along the ranks
  sys_.sum_along_ranks(&dsum, 1, [&](double* a) {
    for (std::size_t i = std::max(own[0], cb.first); i < std::min(own[1], cb.first + cb.size());
         ++i)
      *a += damage[i - own[0]];
  });
  r_.column_damage = dsum / double(cb.size());
  r_.spall = detect_spall(sys_, initial_labels_, int(p_.target_body),
                          cb.origin[0] + (double(cb.n[0]) - 1.5) * h);
  r_.damage_plane =
      damage_plane(sys_, added_damage(), int(p_.target_body), p_.spall_damage_threshold);
  r_.steps = sys_.steps_done();
  r_.nodes = sys_.size();
  r_.half_bonds = sys_.half_bonds();
  r_.dt = sys_.dt();
  r_.stable_dt = sys_.stable_time_step();
  r_.contact_travel_dt = sys_.kinematic_time_step();
  r_.predicted_wave_speed = sys_.predicted_wave_speed(p_.target_body);
  const auto P1 = sys_.momentum();
  const auto& P0 = initial_momentum_;
  const double pn = std::max(std::abs(P0[0]), 1e-300);
  r_.momentum_error = std::sqrt(std::pow(P1[0] - P0[0], 2) + std::pow(P1[1] - P0[1], 2) +
                                std::pow(P1[2] - P0[2], 2)) /
                      pn;
  r_.energy_change = r_.initial_energy > 0
                         ? (sys_.energies().total() - r_.initial_energy) / r_.initial_energy
                         : 0.;
  r_.state_hash = sys_.state_hash();
  if (obs_.finish) obs_.finish(sys_);
}

} // namespace periscale::peridynamics::detail

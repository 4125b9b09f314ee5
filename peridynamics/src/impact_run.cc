#include "periscale/peridynamics/impact_run.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace periscale::peridynamics {

void ImpactProblem::validate() const {
  options.validate();
  if (target_body >= bodies.size())
    throw InvalidParameter("ImpactProblem.target_body", std::to_string(target_body),
                           "< " + std::to_string(bodies.size()));
  require_in_range("impact/speed", speed, 0., 2e4, true);
  require_in_range("solver/end_time", end_time, 0., 1., true);
  require_in_range("tracers/threshold_fraction", threshold_fraction, 0., 1., true);
  require_in_range("tracers/fit_to", fit_to, fit_from, 1., true);
  require_in_range("tracers/section_threshold_fraction", section_threshold_fraction, 0., 1., true);
  require_in_range("ImpactProblem.joint_half_width_x", joint_half_width_x, 0., 1e3);
  require_in_range("ImpactProblem.history_samples", double(history_samples), 1., 1e6);
  require_in_range("spall/rear_fraction", spall_rear_fraction, 0., 0.5, true);
  require_in_range("spall/speed_excess", spall_speed_excess, 0., 1e5, true);
  require_in_range("spall/damage_threshold", spall_damage_threshold, 0., 1., true);
  require_in_range("solver/max_energy_growth", max_energy_growth, 0., 1e3, true);
  require_in_range("output/energy_interval", double(energy_interval), 1., 1e9);
}

MidplaneLayout midplane_layout(const System& s, std::size_t target) {
  const auto& cb = s.bodies().at(target);
  const double h = s.options().spacing;
  const double zc = cb.origin[2] + double(cb.n[2] / 2) * h;
  MidplaneLayout m;
  m.z = zc;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!s.active(i)) continue;
    const auto r = s.reference_position(i); // (any node, on any rank)
    if (std::abs(r[2] - zc) < 0.5 * h) {
      m.x.push_back(r[0]);
      m.y.push_back(r[1]);
      m.body.push_back(s.body_of(i));
      m.node.push_back(i);
    }
  }
  return m;
}

namespace {
std::vector<double> as_doubles(const std::vector<float>& v) {
  return {v.begin(), v.end()};
}
std::vector<float> as_floats(const std::vector<double>& v) {
  return {v.begin(), v.end()};
}
} // namespace

ImpactResult run_impact(const ImpactProblem& p, const std::function<void(System&)>& prepare,
                        const ImpactObserver& obs, const ImpactControl& ctl) {
  p.validate();
  const auto t0 = std::chrono::steady_clock::now();
  System sys(p.bodies, p.options);
  if (prepare) prepare(sys);
  if (ctl.domain != MPI_COMM_NULL) sys.distribute(ctl.domain);
  sys.finalize();
  // an integer number of steps ends exactly at end_time (same end time for any safety factor)
  const double steps = std::ceil(p.end_time / sys.dt() - 1e-9);
  if (!(steps <= max_impact_steps)) // a tiny safety factor or density: a run that never ends
    throw InvalidParameter("solver/time_step", format_double(sys.dt()) + " s",
                           "a step that reaches solver/end_time = " + format_double(p.end_time) +
                               " s in at most " + format_double(max_impact_steps) + " steps",
                           "it would take " + format_double(steps) +
                               " steps; the step is solver/safety_factor x the stable step, "
                               "which the densities, moduli and spacing set")
        .derived_from({"solver/safety_factor", "solver/end_time", "discretization/spacing",
                       "*/density", "*/bulk_sound_speed", "*/shear_modulus"});
  const std::size_t total = std::size_t(steps);
  sys.set_time_step(p.end_time / double(total));

  const auto& cb = sys.bodies()[p.target_body];
  const double h = p.options.spacing, Lx = double(cb.n[0]) * h;
  std::vector<std::size_t> line; // centre line of the column, along x
  for (std::size_t ix = 0; ix < cb.n[0]; ++ix)
    line.push_back(cb.first + (ix * cb.n[1] + cb.n[1] / 2) * cb.n[2] + cb.n[2] / 2);
  ImpactResult r;
  r.tracers = Tracers(sys, line);
  r.section_arrivals =
      SectionArrivals(sys, int(p.target_body), p.section_threshold_fraction * p.speed);
  const std::size_t nq = line.size();
  const std::array<std::size_t, 4> probe{nq / 4, nq / 2, 3 * nq / 4, nq - 1};
  const auto mid = midplane_layout(sys, p.target_body);
  const auto initial_labels = owned_fragment_labels(sys); // of the rank's own nodes
  // damage present at t = 0 (joints) is not spall: the damage-plane criterion sees only the
  // damage the run adds (a 0 mm joint in the rear half was reported as a spall plane); of the
  // rank's own nodes only (damage_plane sums each slab on its owner): nothing gathered
  const auto initial_damage = sys.owned_damage();
  auto added_damage = [&] {
    auto d = sys.owned_damage();
    for (std::size_t i = 0; i < d.size(); ++i) d[i] -= initial_damage[i];
    return d;
  };
  const auto P0 = sys.momentum();
  r.initial_energy = sys.energies().total();

  // (domain decomposition: the probes are shared every step; damage_plane() is collective and
  // needs only each rank's own nodes)
  auto record_history = [&] {
    r.history_time.push_back(sys.time());
    for (auto q : probe) r.history_vx.push_back(sys.velocity(line[q])[0]); // (shared)
    if (!std::isfinite(r.damage_plane_time) &&
        damage_plane(sys, added_damage(), int(p.target_body), p.spall_damage_threshold).found)
      r.damage_plane_time = sys.time();
  };
  auto sample_energy = [&] { // energies() and momentum() are collective
    const auto E = sys.energies();
    const auto P = sys.momentum();
    r.energy_samples.insert(r.energy_samples.end(), {sys.time(), E.kinetic, E.elastic, E.contact,
                                                     E.total(), P[0], P[1], P[2]});
    // growth beyond round-off means the integration is unstable (nothing here adds energy)
    if (r.initial_energy > 0 && E.total() > r.initial_energy * (1. + p.max_energy_growth)) {
      std::ostringstream os;
      os << "unstable run: total energy grew by " << 100. * (E.total() / r.initial_energy - 1.)
         << " % (limit solver/max_energy_growth = " << 100. * p.max_energy_growth << " %) at step "
         << sys.steps_done() << " (t = " << sys.time() << " s) with dt = " << sys.dt()
         << " s. Reduce solver/safety_factor (now " << p.options.safety_factor
         << ") or contact/max_travel_fraction (now " << p.options.contact.max_travel_fraction
         << ").";
      throw std::runtime_error(os.str());
    }
  };
  std::vector<double> ftimes;
  for (double t : p.field_times)
    if (t <= p.end_time * (1 + 1e-12)) ftimes.push_back(t);
  std::sort(ftimes.begin(), ftimes.end());
  // (domain decomposition: the mid-plane nodes are shared, rear_ejection and the field observer
  // work on each rank's own nodes; no rank gathers every node's state)
  auto record_field = [&](std::size_t index) {
    sys.share_nodes(mid.node);
    r.field_times.push_back(sys.time());
    for (auto i : mid.node) {
      const auto x = sys.position(i), v = sys.velocity(i);
      r.midplane_speed.push_back(float(std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])));
      r.midplane_x.push_back(float(x[0]));
      r.midplane_y.push_back(float(x[1]));
    }
    r.rear_ejection.push_back(
        rear_ejection(sys, int(p.target_body), p.spall_rear_fraction, p.spall_speed_excess));
    if (!std::isfinite(r.ejection_time) && r.rear_ejection.back().ejecting())
      r.ejection_time = sys.time();
    if (obs.field) obs.field(sys, index);
  };

  // resume
  const bool use_ckpt = !ctl.checkpoint_path.empty();
  if (use_ckpt)
    r.resumed = sys.read_checkpoint(ctl.checkpoint_path, ctl.signature, [&](const h5::File& f) {
      ImpactResult l = r; // read into a copy: a damaged file leaves r as it was
      l.tracers.restore(f.read_doubles("/run/tracer_times"), f.read_doubles("/run/tracer_data"));
      l.section_arrivals.restore(f.read_doubles("/run/section_arrival_times"));
      l.history_time = f.read_doubles("/run/history_time");
      l.history_vx = f.read_doubles("/run/history_vx");
      l.field_times = f.read_doubles("/run/field_times");
      l.midplane_speed = as_floats(f.read_doubles("/run/midplane_speed"));
      l.midplane_x = as_floats(f.read_doubles("/run/midplane_x"));
      l.midplane_y = as_floats(f.read_doubles("/run/midplane_y"));
      const auto ej = f.read_doubles("/run/rear_ejection");
      l.rear_ejection.clear();
      for (std::size_t k = 0; k + 4 <= ej.size(); k += 4)
        l.rear_ejection.push_back({ej[k], ej[k + 1], ej[k + 2], ej[k + 3]});
      l.energy_samples = f.read_doubles("/run/energy_samples");
      l.initial_energy = f.double_attribute("/", "initial_energy_J");
      l.damage_plane_time = f.double_attribute("/", "damage_plane_time_s");
      l.ejection_time = f.double_attribute("/", "ejection_time_s");
      if (ctl.load_extra) ctl.load_extra(f);
      r = std::move(l);
    });
  std::size_t next_field = r.field_times.size();
  std::size_t next_hist = r.history_time.size();
  sys.share_nodes(line); // the tracers' positions and velocities on every rank (and every step)
  if (!r.resumed) {
    r.tracers.record(sys);
    r.section_arrivals.record(sys);
    record_history();
    next_hist = 1;
    sample_energy();
    while (next_field < ftimes.size() && ftimes[next_field] <= 0.5 * sys.dt()) {
      record_field(next_field);
      ++next_field;
    }
  }
  if (obs.start) obs.start(sys, r.resumed);
  std::vector<std::size_t> shared = line; // current on every rank after each step
  if (obs.step_nodes)
    for (auto i : obs.step_nodes(sys)) shared.push_back(i);
  auto save = [&] { // collective; each rank writes its own nodes (no gather first)
    sys.write_checkpoint(ctl.checkpoint_path, ctl.signature, [&](h5::File& f) {
      // (the run's measurements so far, for the resumed run; what they are: impact_run.h)
      f.write("/run/tracer_times", r.tracers.times(), {"s", "time of each tracer sample"});
      f.write("/run/tracer_data", r.tracers.raw(),
              {"m, m/s, m/s, m/s", "per tracer sample, per centre-line tracer: x, v_x, "
                                   "|v_perp|, |v| (flattened)"});
      f.write("/run/section_arrival_times", r.section_arrivals.times(),
              {"s", "bulk-front arrival time at each cross-section (NaN: not yet)"});
      f.write("/run/history_time", r.history_time, {"s", "time of each history sample"});
      f.write("/run/history_vx", r.history_vx,
              {"m/s", "per history sample: x-velocity of the centre-line tracers at 1/4, 1/2, "
                      "3/4 of the column and at its rear face (flattened)"});
      f.write("/run/field_times", r.field_times, {"s", "time of each mid-plane field"});
      f.write("/run/midplane_speed", as_doubles(r.midplane_speed),
              {"m/s", "per field time, per mid-plane node: speed (flattened)"});
      f.write("/run/midplane_x", as_doubles(r.midplane_x),
              {"m", "per field time, per mid-plane node: current x (flattened)"});
      f.write("/run/midplane_y", as_doubles(r.midplane_y),
              {"m", "per field time, per mid-plane node: current y (flattened)"});
      std::vector<double> ej;
      for (const auto& e : r.rear_ejection)
        ej.insert(ej.end(), {e.time, e.bulk_speed, e.mass_fraction, e.mean_speed});
      f.write("/run/rear_ejection", ej,
              {"s, m/s, 1, m/s", "per field time: time, bulk speed, mass fraction ejected "
                                 "from the rear face, mean speed of the ejecta (flattened)"});
      f.write("/run/energy_samples", r.energy_samples,
              {"s, J, J, J, J, kg m/s, kg m/s, kg m/s",
               "per sample: time, kinetic, elastic, contact, total energy, momentum x, y, z "
               "(flattened)"});
      f.attribute("/", "initial_energy_J", r.initial_energy);
      f.attribute("/", "damage_plane_time_s", r.damage_plane_time);
      f.attribute("/", "ejection_time_s", r.ejection_time);
      if (ctl.save_extra) ctl.save_extra(f);
    });
  };

  const auto t_run = std::chrono::steady_clock::now();
  const double dt = sys.dt();
  while (sys.steps_done() < total) {
    sys.step();
    sys.share_nodes(shared);
    r.tracers.record(sys);
    r.section_arrivals.record(sys); // collective
    const std::size_t n = sys.steps_done();
    while (next_hist <= p.history_samples &&
           sys.time() >= double(next_hist) * p.end_time / double(p.history_samples) - 0.5 * dt) {
      record_history();
      ++next_hist;
    }
    while (next_field < ftimes.size() && sys.time() >= ftimes[next_field] - 0.5 * dt) {
      record_field(next_field);
      ++next_field;
    }
    if (n % p.energy_interval == 0 || n == total) sample_energy();
    if (obs.step) obs.step(sys);
    if (use_ckpt && ctl.checkpoint_interval && n % ctl.checkpoint_interval == 0 && n < total) {
      save();
    }
  }
  r.seconds_stepping =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_run).count();
  // The end of the run gathers no per-node state: every measurement below works on each rank's
  // own nodes (collective, the one-rank values bit for bit); only final_speed is gathered, on
  // the domain's rank 0, which writes the results.
  const double thr = p.threshold_fraction * p.speed;
  r.fit = fit_wave_speed(r.tracers, thr, p.fit_from * Lx, p.fit_to * Lx);
  r.section_fit = fit_arrivals(r.section_arrivals.reference_x(), r.section_arrivals.times(),
                               p.fit_from * Lx, p.fit_to * Lx, dt); // recorded every step
  if (std::isfinite(p.joint_x)) {
    const double w = p.joint_half_width_x;
    r.fit_before_joint = fit_wave_speed(r.tracers, thr, p.fit_from * Lx, p.joint_x - w);
    r.fit_across_joint = fit_wave_speed(r.tracers, thr, p.joint_x + w, p.fit_to * Lx);
  }
  const auto own = sys.owned_nodes();
  {
    std::vector<float> mine(own[1] - own[0]);
    for (std::size_t i = own[0]; i < own[1]; ++i) {
      const auto v = sys.velocity(i);
      mine[i - own[0]] = float(std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
    }
    // owned ranges are consecutive in rank order: every node's on rank 0
    r.final_speed = sys.domain().gather(mine, 0);
  }
  const auto damage = sys.owned_damage();
  for (auto i : mid.node) // from its owner; the other ranks add exact zeros (damage >= 0)
    r.final_damage_midplane.push_back(i >= own[0] && i < own[1] ? float(damage[i - own[0]]) : 0.f);
  sys.domain().sum_of_exclusive(r.final_damage_midplane.data(), r.final_damage_midplane.size());
  double dsum = 0.; // the column's nodes in index order, passed along the ranks
  sys.sum_along_ranks(&dsum, 1, [&](double* a) {
    for (std::size_t i = std::max(own[0], cb.first); i < std::min(own[1], cb.first + cb.size());
         ++i)
      *a += damage[i - own[0]];
  });
  r.column_damage = dsum / double(cb.size());
  r.spall = detect_spall(sys, initial_labels, int(p.target_body),
                         cb.origin[0] + (double(cb.n[0]) - 1.5) * h);
  r.damage_plane = damage_plane(sys, added_damage(), int(p.target_body), p.spall_damage_threshold);
  r.steps = sys.steps_done();
  r.nodes = sys.size();
  r.half_bonds = sys.half_bonds();
  r.dt = sys.dt();
  r.stable_dt = sys.stable_time_step();
  r.contact_travel_dt = sys.kinematic_time_step();
  r.predicted_wave_speed = sys.predicted_wave_speed(p.target_body);
  const auto P1 = sys.momentum();
  const double pn = std::max(std::abs(P0[0]), 1e-300);
  r.momentum_error = std::sqrt(std::pow(P1[0] - P0[0], 2) + std::pow(P1[1] - P0[1], 2) +
                               std::pow(P1[2] - P0[2], 2)) /
                     pn;
  r.energy_change =
      r.initial_energy > 0 ? (sys.energies().total() - r.initial_energy) / r.initial_energy : 0.;
  r.state_hash = sys.state_hash();
  if (obs.finish) obs.finish(sys);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

} // namespace periscale::peridynamics

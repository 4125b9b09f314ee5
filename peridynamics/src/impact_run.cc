#include "periscale/peridynamics/impact_run.h"

#include "impact_recorder.h"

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

std::size_t fit_steps_to_end_time(System& sys, double end_time) {
  const double steps = std::ceil(end_time / sys.dt() - 1e-9);
  if (!(steps <= max_impact_steps)) // a tiny safety factor or density: a run that never ends
    throw InvalidParameter("solver/time_step", format_double(sys.dt()) + " s",
                           "a step that reaches solver/end_time = " + format_double(end_time) +
                               " s in at most " + format_double(max_impact_steps) + " steps",
                           "it would take " + format_double(steps) +
                               " steps; the step is solver/safety_factor x the stable step, "
                               "which the densities, moduli and spacing set")
        .derived_from({"solver/safety_factor", "solver/end_time", "discretization/spacing",
                       "*/density", "*/bulk_sound_speed", "*/shear_modulus"});
  const std::size_t total = std::max<std::size_t>(1, std::size_t(steps));
  sys.set_time_step(end_time / double(total));
  return total;
}

ImpactResult run_impact(const ImpactProblem& p, const std::function<void(System&)>& prepare,
                        const ImpactObserver& obs, const ImpactControl& ctl) {
  p.validate();
  const auto t0 = std::chrono::steady_clock::now();
  System sys(p.bodies, p.options);
  if (prepare) prepare(sys);
  if (ctl.domain != MPI_COMM_NULL) sys.distribute(ctl.domain);
  sys.finalize();
  const std::size_t total = fit_steps_to_end_time(sys, p.end_time);

  ImpactResult r;
  detail::ImpactRecorder rec(sys, p, obs, r);
  const bool use_ckpt = !ctl.checkpoint_path.empty();
  if (use_ckpt)
    r.resumed = sys.read_checkpoint(ctl.checkpoint_path, ctl.signature,
                                    [&](const h5::File& f) { rec.load(f, ctl); });
  rec.begin(r.resumed);
  if (obs.start) obs.start(sys, r.resumed);
  const std::vector<std::size_t> shared = rec.shared_nodes(); // current on every rank each step
  auto save = [&] { // collective; each rank writes its own nodes (no gather first)
    sys.write_checkpoint(ctl.checkpoint_path, ctl.signature, [&](h5::File& f) {
      rec.save(f);
      if (ctl.save_extra) ctl.save_extra(f);
    });
  };

  const auto t_run = std::chrono::steady_clock::now();
  while (sys.steps_done() < total) {
    sys.step();
    sys.share_nodes(shared);
    rec.record_step(total);
    const std::size_t n = sys.steps_done();
    if (use_ckpt && ctl.checkpoint_interval && n % ctl.checkpoint_interval == 0 && n < total)
      save();
  }
  r.seconds_stepping =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_run).count();
  rec.finish();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

} // namespace periscale::peridynamics

// The impact workflow's summary.json, figures and report.md: the run's measurements beside
// the paper's values (the homogeneous rows of Tables 2 and 3, the Hugoniot of eq. (34)).
#include "impact_workflow.h"

#include "periscale/core/hdf5_io.h"
#include "periscale/workflows/study.h"

#include <omp.h>
#include <sys/resource.h>

#include <cmath>
#include <sstream>

namespace periscale::workflows::impact {

using namespace periscale::peridynamics;

void write_summary_and_report(const App& app, const Setup& su, const Run& run, int ranks) {
  const ImpactResult& res = run.result;
  const ImpactProblem& problem = su.problem;
  const std::size_t column = problem.target_body;
  const auto& frags = run.fragments;
  const bool resumed = run.resumed;
  const double rss_mb = run.peak_rss_mb_ranks;
  const std::size_t steps_here = res.steps - run.first_step;
  const double run_s = res.seconds_stepping;
  const double setup_s = res.seconds - run_s;
  const double ns_per_half_bond =
      steps_here ? run_s / (double(steps_here) * double(res.half_bonds)) * 1e9 : NAN;
  const auto& fit = res.fit;
  const double up = impedance_match_particle_speed(steel_4340_hugoniot(),
                                                   westerly_granite_hugoniot(), su.problem.speed);
  const auto hug = westerly_granite_hugoniot();
  const double U = hug.c0 + hug.s * up; // eq. (34)
  const double h = su.problem.options.spacing;
  const double c_pred = res.predicted_wave_speed;
  const Material& g = problem.bodies[column].material;
  // continuum P-wave speed of the model: bond-based sqrt(9K / 5rho) (nu = 1/4), state-based
  // sqrt((K + 4G/3) / rho)
  const bool state_based = is_state_based(su.problem.options.bond_model);
  const double c_cont = state_based
                            ? std::sqrt((g.bulk_modulus + 4. * g.shear_modulus / 3.) / g.density)
                            : std::sqrt(9. * g.bulk_modulus / (5. * g.density));
  const bool spall = res.spall.spalled;
  const double mom_err = res.momentum_error;
  const double en_err = std::abs(res.energy_change);
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const bool wave_detected = std::isfinite(fit.speed) && fit.speed > 0.;

  const bool strong = su.problem.speed > 3000.;
  // the homogeneous rows of the paper's Tables 2 and 3 (reference-values.csv)
  StudyCase homogeneous;
  homogeneous.paper_case = "homogeneous";
  const double paper_speed =
      paper_value(default_reference_file(), homogeneous, su.problem.speed, {2, 3});
  const std::string summary = json_object({
      {"workflow", json_string("impact")},
      {"git_revision", json_string(git_revision())},
      {"impact_speed_m_s", json_number(su.problem.speed)},
      {"spacing_m", json_number(h)},
      {"nodes", std::to_string(res.nodes)},
      {"half_bonds", std::to_string(res.half_bonds)},
      {"wave_speed_m_s", json_number(wave_detected ? fit.speed : NAN)},
      {"wave_detected", wave_detected ? "true" : "false"},
      {"bulk_front_speed_m_s", json_number(res.section_fit.speed)},
      {"bulk_front_speed_stderr_m_s", json_number(res.section_fit.stderr)},
      {"bulk_front_threshold_m_s", json_number(res.section_arrivals.threshold())},
      {"kernel_isa", json_string(active_kernel_isa())},
      {"stable_dt_s", json_number(res.stable_dt)},
      {"contact_travel_dt_s", json_number(res.contact_travel_dt)},
      {"wave_speed_stderr_m_s", json_number(fit.stderr)},
      {"wave_speed_fit_points", std::to_string(fit.points)},
      {"predicted_lattice_wave_speed_m_s", json_number(c_pred)},
      {"continuum_wave_speed_m_s", json_number(c_cont)},
      {"particle_velocity_m_s", json_number(up)},
      {"hugoniot_shock_speed_m_s", json_number(U)},
      {"paper_wave_speed_m_s", json_number(paper_speed)},
      {"spall", spall ? "true" : "false"},
      {"spall_connectivity_mass_kg", json_number(res.spall.mass)},
      {"spall_damage_plane", res.damage_plane.found ? "true" : "false"},
      {"spall_damage_plane_x_m", json_number(res.damage_plane.x)},
      {"spall_damage_plane_thickness_m", json_number(res.damage_plane.thickness)},
      {"spall_damage_plane_first_time_s", json_number(res.damage_plane_time)},
      {"rear_ejection_first_time_s", json_number(res.ejection_time)},
      {"rear_ejection_mass_fraction_last",
       json_number(res.rear_ejection.empty() ? NAN : res.rear_ejection.back().mass_fraction)},
      {"rear_ejection_mean_speed_last_m_s",
       json_number(res.rear_ejection.empty() ? NAN : res.rear_ejection.back().mean_speed)},
      {"bulk_speed_last_m_s",
       json_number(res.rear_ejection.empty() ? NAN : res.rear_ejection.back().bulk_speed)},
      {"fragments", std::to_string(frags.size())},
      {"momentum_rel_error", json_number(mom_err)},
      {"energy_rel_error", json_number(en_err)},
      {"steps", std::to_string(res.steps)},
      {"dt_s", json_number(res.dt)},
      {"end_time_s", json_number(double(res.steps) * res.dt)},
      {"ns_per_half_bond", json_number(ns_per_half_bond)},
      {"seconds_stepping", json_number(run_s)},
      {"seconds_setup", json_number(setup_s)},
      {"peak_rss_mb", json_number(ru.ru_maxrss / 1024.)},
      {"peak_rss_mb_max_over_ranks", json_number(rss_mb)},
      {"threads", std::to_string(omp_get_max_threads())},
      {"ranks", std::to_string(ranks)},
      {"resumed_from_checkpoint", resumed ? "true" : "false"},
      {"state_hash", json_string(std::to_string(res.state_hash))},
  });
  h5::write_text_atomic(app.output("summary.json").string(), summary + "\n");

  bool figures = false;
  if (su.plots) figures = run_plot_script("plot_impact.py", {app.output_dir().string()});

  std::ostringstream md;
  md << "# Impact: steel on Westerly granite at " << su.problem.speed << " m/s\n\n"
     << (state_based ? "State-based peridynamics (linear peridynamic solid, influence "
                     : "Bond-based peridynamics (")
     << (state_based ? to_string(su.problem.options.influence_function) + ")"
                     : to_string(su.problem.options.bond_model) + " bonds, eq. (33))")
     << ", "
     << "spacing " << h * 1e3 << " mm, horizon " << su.problem.options.horizon_factor
     << " spacings, partial volume " << to_string(su.problem.options.partial_volume)
     << ", surface correction " << to_string(su.problem.options.surface_correction) << ", contact "
     << (su.problem.options.contact.enabled ? "on" : "off") << "; " << res.nodes << " nodes, "
     << res.half_bonds << " half-bonds; dt = " << fmt(res.dt, 4)
     << " s (S = " << su.problem.options.safety_factor << "), " << res.steps << " steps to "
     << fmt(double(res.steps) * res.dt * 1e6, 5) << " us; git " << git_revision() << ".\n\n"
     << "| quantity | this run | paper |\n|---|---|---|\n"
     << "| wave speed from tracer first-motion times [m/s] | "
     << (wave_detected ? fmt(fit.speed) + " ± " + fmt(fit.stderr, 3) + " (" +
                             std::to_string(fit.points) + " tracers)"
                       : std::string("no wave detected"))
     << " | " << (std::isfinite(paper_speed) ? fmt(paper_speed) : std::string("-")) << " |\n"
     << "| bulk-front speed: cross-section mean x-velocity above "
     << fmt(res.section_arrivals.threshold(), 3) << " m/s [m/s] | "
     << (res.section_fit.detected
             ? fmt(res.section_fit.speed) + " ± " + fmt(res.section_fit.stderr, 3) + " (" +
                   std::to_string(res.section_fit.points) + " sections)"
             : std::string("no front detected"))
     << " | - |\n"
     << "| long-wave speed the lattice predicts, sqrt(C11/rho) [m/s] | " << fmt(c_pred)
     << " | - |\n"
     << (state_based ? "| state-based continuum sqrt((K + 4G/3)/rho) [m/s] | "
                     : "| bond-based continuum sqrt(9K/(5 rho)) [m/s] | ")
     << fmt(c_cont) << " | - |\n"
     << "| measured longitudinal speed of Westerly granite [m/s] | - | 5330 |\n"
     << "| particle speed u_p, impedance match (Steinberg 4340 / eq. (34)) [m/s] | " << fmt(up)
     << " | "
     << (su.problem.speed == 100.    ? "86.5"
         : su.problem.speed == 4000. ? "2924"
                                     : "-")
     << " |\n"
     << "| Hugoniot shock speed U = 2.10 km/s + 1.63 u_p [m/s] | " << fmt(U) << " | "
     << (su.problem.speed == 100.    ? "2241"
         : su.problem.speed == 4000. ? "6866"
                                     : "-")
     << " |\n"
     << "| rear-face spall, connectivity (a piece broken off the rear face) | "
     << (spall ? "yes" : "no") << " | "
     << (su.problem.speed == 100. ? "yes (Fig. 9, by 1876 us)" : "no") << " |\n"
     << "| rear-face spall, damage plane (mean slab damage >= " << su.problem.spall_damage_threshold
     << ", rear part moving away) | "
     << (res.damage_plane.found
             ? "yes: plane at x = " + fmt(res.damage_plane.x * 1e3, 4) + " mm, " +
                   fmt(res.damage_plane.thickness * 1e3, 3) + " mm thick, first seen at " +
                   fmt(res.damage_plane_time * 1e6, 4) + " us"
             : std::string("no"))
     << " | Fig. 9: a section broken away at the right end by 1876 us |\n"
     << "| rear-end ejection (rear " << 100. * su.problem.spall_rear_fraction
     << " % faster than the median + " << su.problem.spall_speed_excess
     << " m/s) at the last output time | "
     << (res.rear_ejection.empty()
             ? std::string("-")
             : fmt(100. * res.rear_ejection.back().mass_fraction, 3) + " % of the column mass at " +
                   fmt(res.rear_ejection.back().mean_speed, 4) + " m/s; median " +
                   fmt(res.rear_ejection.back().bulk_speed, 3) + " m/s")
     << " | Sec. 6.2 at 250 us: spall leaves above 99 m/s, most of the column 20-30 m/s |\n"
     << "| momentum error, energy change | " << fmt(mom_err, 3) << ", " << fmt(en_err, 3)
     << " | - |\n\n"
     << (strong ? "At this speed the shock is strong (U above the longitudinal speed): the "
                  "tracer speed should follow the Hugoniot.\n\n"
                : "At this speed the shock is weak (U below the longitudinal speed): the "
                  "first motion travels at the elastic wave speed.\n\n")
     << "Energy is not conserved when bonds break or yield (dissipation); the figure is "
        "reported, not asserted. Spall: a fragment of the column other than the largest, "
        "touching the rear face, with at least 0.1 % of the column mass.\n\n";
  if (figures)
    md << "![Tracer first-motion times and the fit](arrival_times.png)\n\n"
       << "![Mid-plane speed and damage at the output times](midplane.png)\n\n";
  else
    md << "(figures not made: see the warning on stderr)\n\n";
  md << "Files: `snapshots.xdmf` + `snapshot_*.h5` (ParaView), `arrival_times.csv`, "
        "`tracer_velocity.csv`, `fragments.csv`, `energy.csv` (energies and momentum over "
        "time), `summary.json`, `parameters.prm`.\n";
  h5::write_text_atomic(app.output("report.md").string(), md.str());
  std::cerr << "[impact] wave speed "
            << (wave_detected ? fmt(fit.speed) + " +- " + fmt(fit.stderr, 3) + " m/s"
                              : std::string("no wave detected"))
            << ", bulk front "
            << (res.section_fit.detected ? fmt(res.section_fit.speed) + " m/s"
                                         : std::string("none"))
            << ", spall " << (spall ? "yes" : "no") << "; wrote "
            << app.output("report.md").string() << std::endl;
}

} // namespace periscale::workflows::impact

// Stage 5 of a study (study_run.h): report.md, the study's values beside the paper's.
#include "periscale/core/hdf5_io.h"
#include "periscale/peridynamics/bond_models.h"

#include "ensemble_outputs.h"
#include "study_run.h"

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

namespace periscale::workflows::detail {

namespace fs = std::filesystem;

void StudyRun::bulk_front_table(std::ostringstream& md, std::size_t v) const {
  const double thr = base.problem.section_threshold_fraction * opt.speeds[v];
  md << "Bulk front (a cross-section's mean x-velocity above " << fmt(thr, 4)
     << " m/s = tracers/section_threshold_fraction x impact speed; fitted over the same part of "
        "the column; N counts the realizations whose front was detected)"
     << (opt.speeds[v] > 3000.
             ? ". At this speed the first-motion speed above is set by single nodes knocked ahead "
               "through contacts and varies chaotically between realizations (docs/"
               "peridynamics.md, 'Wave speed at 4000 m/s'): read ensemble − naive here"
             : std::string())
     << ":\n\n"
     << "| case | N | bulk-front speed, ensemble [m/s] | naive [m/s] | difference [m/s] "
        "|\n|---|---|---|---|---|\n";
  for (std::size_t c = 0; c < cases.size(); ++c) {
    if (!stats.count({c, v})) continue;
    const auto& st = stats.at({c, v});
    md << "| " << cases[c].label << " | " << st.front.n << "/" << st.n << " | "
       << (st.front.n ? fmt(st.front.mean) : std::string("no front detected"));
    if (st.front.n > 1)
      md << " ± " << fmt(st.front.ci95, 3) << " (SD " << fmt(st.front.sd, 3) << ")";
    md << " | " << (std::isfinite(st.naive_front) ? fmt(st.naive_front) : "-") << " | "
       << (std::isfinite(st.front_diff) && st.front.n > 1
               ? fmt(st.front_diff, 4) + " ± " + fmt(st.front_diff_ci, 3)
               : "-")
       << " |\n";
  }
  md << "\n";
}

// Disorder toughness (paper Sec. 6.2, Fig. 12: the homogeneous column spalls at 100 m/s, the
// perturbed and m = 0.5 columns do not), one row per spall criterion: the homogeneous outcome,
// each disordered case's spall count with its Wilson 95 % interval, and a verdict. Reproduced:
// the homogeneous column spalls and in every disordered case spall is the minority outcome at
// 95 % confidence (upper bound < 1/2). Not reproduced: in some disordered case spall is the
// majority at 95 % (lower bound > 1/2). Otherwise inconclusive at this N.
void StudyRun::toughness_table(std::ostringstream& md, std::size_t v) const {
  std::size_t hom = cases.size();
  for (std::size_t c = 0; c < cases.size(); ++c)
    if (cases[c].name == "homogeneous" && stats.count({c, v})) hom = c;
  std::vector<std::size_t> tough;
  for (std::size_t c = 0; c < cases.size(); ++c)
    if (stats.count({c, v}) && std::find(def.toughness_cases.begin(), def.toughness_cases.end(),
                                         cases[c].name) != def.toughness_cases.end())
      tough.push_back(c);
  md << "**Disorder toughness** (paper Sec. 6.2, Fig. 12: spall in the homogeneous column at 100 "
        "m/s, none with ";
  for (std::size_t k = 0; k < def.toughness_cases.size(); ++k)
    md << (k ? ", " : "") << def.toughness_cases[k];
  md << "). Verdict: *reproduced* when the homogeneous column spalls and every disordered case "
        "spalls in under half of its realizations at 95 % confidence (Wilson upper bound < 0.5); "
        "*not reproduced* when some disordered case spalls in over half (lower bound > 0.5); "
        "*inconclusive* otherwise; *not testable* when the homogeneous column does not "
        "spall.\n\n| spall criterion | "
        "homogeneous |";
  for (std::size_t c : tough) md << " " << cases[c].label << " |";
  md << " verdict |\n|---|---|";
  for (std::size_t k = 0; k < tough.size(); ++k) md << "---|";
  md << "---|\n";
  using Count = std::size_t CaseStats::*;
  const std::pair<const char*, Count> criteria[] = {
      {"connectivity (a rear piece broken off)", &CaseStats::spalls},
      {"damage plane with the rear moving away", &CaseStats::plane_spalls},
      {"rear-end ejection (Figs. 8, 12)", &CaseStats::ejections}};
  for (const auto& [label, count] : criteria) {
    const bool hom_spalls = hom < cases.size() && stats.at({hom, v}).*count > 0;
    md << "| " << label << " | " << (hom < cases.size() ? (hom_spalls ? "yes" : "no") : "not run")
       << " |";
    bool all_below = !tough.empty(), some_above = false;
    for (std::size_t c : tough) {
      const auto& st = stats.at({c, v});
      const auto [lo, hi] = wilson(st.*count, st.n);
      md << " " << st.*count << "/" << st.n << " (" << fmt(lo, 2) << "–" << fmt(hi, 2) << ") |";
      all_below = all_below && hi < 0.5;
      some_above = some_above || lo > 0.5;
    }
    md << " "
       << (hom >= cases.size() ? "not testable (no homogeneous run)"
           : !hom_spalls       ? "not testable"
           : all_below         ? "**reproduced**"
           : some_above        ? "**not reproduced**"
                               : "inconclusive at this N")
       << " |\n";
  }
  md << "\n";
}

// Stage 4, report (rank 0): report.md beside the paper's values, from the gathered statistics.
// The homogeneous column's lattice long-wave speed under both neighbour-volume conventions (a
// static lattice sum, System::predicted_wave_speed): where the study's homogeneous rows sit
// against the paper's, which no convention reaches as a long-wave speed (issue 39).
void StudyRun::discretization_note(std::ostringstream& md) const {
  using namespace periscale::peridynamics;
  const auto& o = base.problem.options;
  const auto& col = base.problem.bodies.at(base.problem.target_body);
  auto lattice_speed = [&](PartialVolume pv) {
    SolverOptions so = o;
    so.partial_volume = pv;
    const double h = o.spacing;
    System s({{col.name, col.material, {0, 0, 0}, {h, h, h}, {}}}, so);
    return s.predicted_wave_speed(0);
  };
  const PartialVolume other =
      o.partial_volume == PartialVolume::linear ? PartialVolume::none : PartialVolume::linear;
  md << "Lattice long-wave speed of the homogeneous column: **"
     << fmt(lattice_speed(o.partial_volume), 5)
     << " m/s** with this study's neighbour volumes (`discretization/partial_volume = "
     << to_string(o.partial_volume) << "`), " << fmt(lattice_speed(other), 5) << " m/s with `"
     << to_string(other)
     << "`; paper 5334 m/s (Table 2) and 5434 m/s (Fig. 8). The paper's own discretization "
        "(0.5 mm, δ = 3h, S = 0.1, full neighbour volumes: inferred) is the preset "
        "`examples/paper_discretization.prm`.\n\n";
}

void StudyRun::report() const {
  if (user_problem) return report_problem();
  // ---- 5. report ----------------------------------------------------------------------------
  const auto& o = base.problem.options;
  std::ostringstream md;
  std::vector<StudyRow> rows; // for the workflow's own report section
  md << "# " << def.name << ": " << def.description << "\n\n"
     << "Steel on Westerly granite (Fig. 8), "
     << (is_state_based(o.bond_model)
             ? "state-based peridynamics (linear peridynamic solid, influence " +
                   to_string(o.influence_function) + ")"
             : "bond-based peridynamics (" + to_string(o.bond_model) + " bonds, eq. (33))")
     << ", spacing **" << o.spacing * 1e3 << " mm** (paper 0.5 mm), horizon " << o.horizon_factor
     << " spacings, safety factor " << o.safety_factor
     << " (paper 0.1) unless a case sets its own, bond rules: stiffness "
     << to_string(o.stiffness_rule) << ", s0 " << to_string(o.critical_stretch_rule)
     << ", column compressive yield ratio Y_c/Y = "
     << base.problem.bodies[base.problem.target_body].material.compressive_yield_ratio
     << " (1: the paper's symmetric Fig. 6)"
     << "; **N = " << opt.realizations << "** realizations per random case (seed " << opt.seed
     << "), " << ranks << " MPI rank(s)"
     << (opt.ranks_per_realization > 1
             ? " in groups of " + std::to_string(opt.ranks_per_realization) + " per run"
             : std::string())
     << "; git " << git_revision() << ".\n\n"
     << "Strategy 1 (ensemble): mean ± 95 % CI (Student t) over realizations. Strategy 2 "
        "(naive averaging): one run with every random property replaced by its mean "
        "(eq. (32)). Difference = ensemble mean − naive, with the 95 % half-width of the "
        "ensemble mean combined with the naive run's own fit error. Paper values are for "
        "comparison only (its resolution, safety factor and, for random cases, a single "
        "realization).\n\n";
  discretization_note(md);
  for (std::size_t v = 0; v < opt.speeds.size(); ++v) {
    md << "## " << opt.speeds[v] << " m/s, to " << opt.end_times[v] * 1e6 << " us\n\n"
       << "Spall, by each criterion that `table.csv` holds (realizations that spall / N, "
          "95 % Wilson interval; naive: the naive run): connectivity (a rear fragment "
          "separated), damage plane (a fully damaged plane with the rear moving away), rear "
          "ejection (rear-face material ejected faster than the bulk).\n\n"
       << "| case | N | wave speed, ensemble [m/s] | naive [m/s] | difference [m/s] | paper "
          "[m/s] | spall: connectivity | spall: damage plane | spall: rear ejection | naive "
          "spall (conn. / plane / ejection) | mean damage | s / realization |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (std::size_t c = 0; c < cases.size(); ++c) {
      if (!stats.count({c, v})) continue;
      const auto& st = stats.at({c, v});
      // N: realizations, and of them those whose wave was detected (the wave speed's sample)
      md << "| " << cases[c].label << " | " << st.n;
      if (st.wave.n != st.n) md << " (wave in " << st.wave.n << ")";
      md << " | " << (st.wave.n ? fmt(st.wave.mean) : std::string("no wave detected"));
      if (st.wave.n > 1)
        md << " ± " << fmt(st.wave.ci95, 3) << " (SD " << fmt(st.wave.sd, 3) << ")";
      md << " | "
         << (st.has_naive ? std::isfinite(st.naive_wave) ? fmt(st.naive_wave)
                                                         : std::string("no wave detected")
                          : "-")
         << " | "
         << (st.has_naive && st.wave.n > 1 && std::isfinite(st.diff)
                 ? fmt(st.diff, 4) + " ± " + fmt(st.diff_ci, 3)
                 : "-")
         << " | " << (std::isfinite(st.paper) ? fmt(st.paper) : "-");
      for (const std::size_t k : {st.spalls, st.plane_spalls, st.ejections}) {
        md << " | " << k << "/" << st.n;
        if (st.n > 1) {
          const auto [lo, hi] = wilson(k, st.n);
          md << " (" << fmt(lo, 2) << "–" << fmt(hi, 2) << ")";
        }
      }
      auto yn = [](bool b) { return b ? "yes" : "no"; };
      md << " | "
         << (st.has_naive ? std::string(yn(st.naive_spall)) + " / " + yn(st.naive_plane) + " / " +
                                yn(st.naive_ejection)
                          : std::string("-"))
         << " | " << fmt(st.damage.mean, 3) << " | " << fmt(st.seconds, 3) << " |\n";
    }
    md << "\n";
    bulk_front_table(md, v);
    if (!def.toughness_cases.empty()) toughness_table(md, v);
    if (figures)
      md << "![Mid-plane speed, ensemble mean and realization 0, at " << speed_key(opt.speeds[v])
         << "](midplane_speed_" << speed_key(opt.speeds[v]) << ".png)\n\n"
         << "![Rear-face velocity, ensemble mean ± 95 % CI and naive](tracer_velocity_"
         << speed_key(opt.speeds[v]) << ".png)\n\n";
  }
  if (def.compare_cases_fields) {
    md << "## Largest differences of the velocity-magnitude fields between cases (all nodes, "
          "end time)\n\n| speed [m/s] | case a | case b | max abs difference [m/s] | max "
          "speed [m/s] | relative | RMS difference [m/s] |\n|---|---|---|---|---|---|---|\n";
    std::istringstream in(field_differences_csv);
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::string x;
      std::stringstream ss(line);
      md << "|";
      while (std::getline(ss, x, ',')) md << " " << x << " |";
      md << "\n";
    }
    md << "\n";
  }
  if (figures) md << "![Ensemble mean wave speed against N](wave_speed_convergence.png)\n\n";
  if (figures && fs::exists(app.output("property_fields.png")))
    md << "![Property fields on the mid-plane, realization 0 (Fig. 14)](property_fields.png)\n\n";
  if (!figures) md << "(figures not made: see the warning on stderr)\n\n";
  if (def.extra_report) {
    for (std::size_t v = 0; v < opt.speeds.size(); ++v)
      for (std::size_t c = 0; c < cases.size(); ++c)
        if (stats.count({c, v})) {
          const auto& st = stats.at({c, v});
          rows.push_back({cases[c].name, cases[c].label, opt.speeds[v], st.n, st.wave.mean,
                          st.wave.ci95, st.naive_wave});
        }
    md << def.extra_report(context(*this), rows);
  }
  effective_report(md);
  if (!missing.empty()) {
    md << "## Missing runs\n\n**" << missing.size() << " of " << jobs.size()
       << " planned runs have no finished file**; the statistics above use the runs present "
          "(N per row). Run them (e.g. `--set study/realization_range=a:b --set "
          "study/stage=run`) and gather again:\n\n";
    for (std::size_t k = 0; k < missing.size() && k < 50; ++k) md << "- `" << missing[k] << "`\n";
    if (missing.size() > 50) md << "- ... and " << missing.size() - 50 << " more\n";
    md << "\n";
  }
  if (revisions.size() > 1) {
    md << "**The gathered runs come from " << revisions.size() << " git revisions** (";
    std::size_t k = 0;
    for (const auto& r : revisions) md << (k++ ? ", " : "") << "`" << r << "`";
    md << "): realization files are keyed by their physics inputs and file format, so a "
          "rebuild does not recompute them; check that the revisions do not differ in the "
          "physics.\n\n";
  }
  md << "Cases:\n\n";
  for (const auto& c : cases) md << "- `" << c.name << "`: " << c.heterogeneity.describe() << "\n";
  md << "\nFiles: `table.csv`, `wave_speed_convergence.csv`, `tracer_velocity_ensemble.csv`"
     << (def.compare_cases_fields ? ", `field_differences.csv`" : "")
     << ", `ensemble.h5` (every realization's results and the statistics; "
        "`ensemble_midplane_<case>_<speed>.xdmf` show the mean and SD of the mid-plane speed "
        "over time in ParaView), "
        "`realizations/` and `naive/` (one file per run; re-running resumes), `summary.json`, "
        "`parameters.prm`.\n";
  h5::write_text_atomic(app.output("report.md").string(), md.str());
  if (!missing.empty())
    std::cerr << "[" << def.name << "] warning: " << missing.size() << " of " << jobs.size()
              << " planned runs are missing (first: " << missing.front()
              << "); the report lists them" << std::endl;
  if (revisions.size() > 1)
    std::cerr << "[" << def.name << "] note: the gathered runs come from " << revisions.size()
              << " git revisions (see report.md)" << std::endl;
  std::cerr << "[" << def.name << "] wrote " << app.output("report.md").string() << std::endl;
}

} // namespace periscale::workflows::detail

// The study's parameters: the generic property-field section and the study/ section (cases,
// speeds, realizations and their range, checkpoints, reference values), declared and parsed.
#include "periscale/workflows/study.h"

#include "periscale/core/errors.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/random_field_parameters.h"

#include "study_run.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace periscale::workflows {

using namespace periscale::peridynamics;
namespace P = dealii::Patterns;
using dealii::ParameterHandler;
using detail::Options;

// ---- the generic property field section ---------------------------------------------------

void declare_custom_field(ParameterHandler& prm) {
  prm.enter_subsection("custom_field");
  prm.declare_entry("enabled", "false", P::Bool(),
                    "Add a case 'custom' with one property field of the column drawn from any "
                    "randomfields model and marginal (subsections correlation, marginal) or read "
                    "from an HDF5 array.");
  prm.declare_entry("property", "density", P::Selection(node_property_names.allowed()),
                    "Which node property the field sets (SI units: kg/m^3, Pa, Pa, -, Pa; "
                    "shear_modulus is read by solver/bond_model = lps only).");
  prm.declare_entry("hdf5_file", "", P::Anything(),
                    "If set: read the field from this HDF5 file (one double per column node, "
                    "shape nx x ny x nz in C order, z fastest) instead of drawing it; the same "
                    "field in every realization.");
  prm.declare_entry("hdf5_dataset", "/field", P::Anything(), "Dataset in hdf5_file.");
  CorrelationParameters::declare(prm, "1", 3e-3);
  MarginalParameters::declare(prm);
  prm.leave_subsection();
}

std::vector<StudyCase> parse_custom_field(ParameterHandler& prm) {
  prm.enter_subsection("custom_field");
  const bool on = prm.get_bool("enabled");
  PropertyFieldSpec f;
  f.property = node_property_names.parse(prm.get("property"), "custom_field/property");
  f.hdf5_file = prm.get("hdf5_file");
  f.hdf5_dataset = prm.get("hdf5_dataset");
  CorrelationParameters cp;
  cp.parse(prm, "custom_field/");
  MarginalParameters mp;
  mp.parse(prm, "custom_field/");
  prm.leave_subsection();
  f.parameter_section = "custom_field";
  if (!on) return {};
  if (cp.cases.size() != 1)
    throw InvalidParameter("custom_field/correlation/alpha", std::to_string(cp.cases.size()),
                           "one exponent");
  f.correlation = cp.cases[0];
  f.marginal = mp.marginal;
  f.correlated = mp.correlated;
  f.fluctuation_divisor = mp.fluctuation_divisor;
  StudyCase c;
  c.name = "custom";
  c.label = "custom " + to_string(f.property) + " field";
  c.heterogeneity.fields.push_back(f);
  return {c};
}

namespace {

std::pair<std::size_t, std::size_t> parse_realization_range(const std::string& text) {
  const std::string allowed =
      "empty (every realization) or a:b with integers 0 <= a < b (realizations a .. b-1)";
  const std::string t = dealii::Utilities::trim(text);
  if (t.empty()) return {0, std::numeric_limits<std::size_t>::max()};
  const auto colon = t.find(':');
  if (colon == std::string::npos) throw InvalidParameter("study/realization_range", t, allowed);
  auto number = [&](const std::string& x) -> std::size_t {
    const std::string y = dealii::Utilities::trim(x);
    if (y.empty() || y.find_first_not_of("0123456789") != std::string::npos || y.size() > 9)
      throw InvalidParameter("study/realization_range", t, allowed);
    return std::size_t(std::stoul(y));
  };
  const std::size_t a = number(t.substr(0, colon)), b = number(t.substr(colon + 1));
  if (!(a < b)) throw InvalidParameter("study/realization_range", t, allowed);
  return {a, b};
}

} // namespace

void detail::declare_study(ParameterHandler& prm, const StudyDefinition& def) {
  prm.enter_subsection("study");
  prm.declare_entry("speeds", def.default_speeds, P::List(P::Double(0.), 1),
                    "Impact speeds [m/s] (paper: 100 and 4000).");
  prm.declare_entry("end_times", def.default_end_times, P::List(P::Double(0.), 1),
                    "Simulated time [s] for each speed, same order (paper: 250 us at 100 m/s, "
                    "15 us at 4000 m/s).");
  prm.declare_entry("field_fractions", def.default_field_fractions, P::List(P::Double(0., 1.), 1),
                    "Mid-plane speed fields are kept at these fractions of the end time "
                    "(ensemble mean and SD per node; paper Figs. 12-16).");
  prm.declare_entry("realizations", std::to_string(def.default_realizations), P::Integer(1),
                    "Monte Carlo realizations N per random case (Strategy 1). Deterministic "
                    "cases run once. Raising N keeps the realizations already done.");
  prm.declare_entry("seed", "20161", P::Integer(0),
                    "Study seed; realization r of a case is drawn from (seed, r) alone.");
  prm.declare_entry("cases", def.default_cases, P::Anything(),
                    "Comma-separated case names to run, or 'all'.");
  prm.declare_entry("naive_average", def.naive_by_default ? "true" : "false", P::Bool(),
                    "Strategy 2: one run per random case with every random property replaced "
                    "by its mean (eq. (32)), compared with the ensemble mean.");
  prm.declare_entry("deterministic_as_ensembles", "false", P::Bool(),
                    "Also run N realizations and a naive run of deterministic cases "
                    "(a check: their SD must be 0 and the mean equal the naive run).");
  prm.declare_entry("realization_range", "", P::Anything(),
                    "Run only realizations a .. b-1 of every random case ('a:b'; empty: all), "
                    "e.g. one range per job of a batch job array. The naive run and the "
                    "deterministic cases belong to the range that holds 0. Jobs with "
                    "different ranges may share one output folder at the same time.");
  prm.declare_entry(
      "body", "", P::Anything(),
      "A problem file (problem/bodies, docs/problem-files.md): the body whose heterogeneity each "
      "case sets (it declares none of its own). Empty: the problem's only body if it has one. "
      "Must be empty for the paper's problem (the cases set the column's).");
  prm.declare_entry(
      "loading", "", P::Anything(),
      "A problem file: what study/speeds set, by name, a comma-separated list of bodies (their "
      "initial speed, along the direction of their velocity in the file, +x if that is zero) "
      "and boundary conditions of kind velocity (the magnitude of their velocity vector; their "
      "time function stays), e.g. both platens of a Brazilian test. Required on a problem file; "
      "must be empty for the paper's problem (the impactor's speed).");
  prm.declare_entry("ranks_per_realization", "1", P::Integer(1),
                    "MPI ranks that share each run (one impact run decomposed over them, "
                    "bit-identical to one rank; for lattices too large or slow for one rank). "
                    "The job's ranks form groups of this size, which take the runs round "
                    "robin; it must divide the number of ranks. 1: one run per rank.");
  prm.declare_entry("stage", "all", P::Selection("all|run|gather"),
                    "run: compute this job's realizations (study/realization_range) and stop; "
                    "gather: compute nothing, build ensemble.h5, tables, figures and report "
                    "from the realization files present, listing the missing ones; all: run, "
                    "then gather.");
  prm.declare_entry("reference_file", "default", P::Anything(),
                    "The paper's tables for side-by-side comparison: 'default' (the "
                    "reference-values.csv shipped in share/periscale), a CSV path (must exist), "
                    "or 'none' (or empty: no paper column).");
  prm.leave_subsection();
  prm.enter_subsection("effective_model");
  prm.declare_entry("enabled", "false", P::Bool(),
                    "Strategy 3 (paper Sec. 4, eqs. (24)-(28)): after the gather, calibrate per "
                    "random case one deterministic peridynamic model on the naive specimen whose "
                    "single run reproduces the ensemble mean (docs/effective_model.md), check it "
                    "on the independent realizations and at the other speeds, and report the "
                    "three strategies side by side with their costs.");
  prm.declare_entry("fitted_parameters",
                    "stiffness_scale, micromodulus_exponent, critical_stretch_scale",
                    P::MultipleSelection(effective_parameter_names.allowed()),
                    "What the fit varies: stiffness_scale (K_eff / <K>, also G), "
                    "micromodulus_exponent (alpha of c(|xi|) ~ (delta/|xi|)^alpha at a fixed "
                    "bulk modulus: the wave's dispersion), critical_stretch_scale (s0_eff / "
                    "<s0>), yield_scale (Y_eff / <Y>). The others stay at 1 (exponent 0).");
  prm.declare_entry("targets", "histories, wave_speed, bulk_front_speed, damage",
                    P::MultipleSelection("histories|wave_speed|bulk_front_speed|damage"),
                    "Ensemble-mean observables the fit reproduces, each residual in standard "
                    "errors of the mean: the four centre-line tracer x-velocity histories, the "
                    "first-motion and bulk-front speeds, the column damage.");
  prm.declare_entry("calibration_fraction", "0.5", P::Double(0., 1.),
                    "Realizations 0 .. floor(fraction N) - 1 at the calibration speed are the "
                    "calibration set, the rest the independent check set (each needs >= 2).");
  prm.declare_entry("calibration_speed", "0", P::Double(0.),
                    "The impact speed [m/s] whose ensemble calibrates (one of study/speeds); 0: "
                    "the first of study/speeds. The model is then checked at the other speeds "
                    "against their whole ensembles.");
  prm.declare_entry("max_iterations", "12", P::Integer(1, 1000),
                    "Trust-region iterations at most (each costs 1 + fitted runs).");
  prm.leave_subsection();
  prm.enter_subsection("output");
  prm.declare_entry("plots", "true", P::Bool(), "PNG figures (python3-matplotlib).");
  prm.leave_subsection();
  prm.enter_subsection("debug");
  prm.declare_entry("sigkill_after_realizations", "0", P::Integer(0),
                    "Testing only: SIGKILL this process after it has finished this many "
                    "realizations in this run (0: never).");
  prm.leave_subsection();
}

detail::Options detail::parse_study(ParameterHandler& prm) {
  Options o;
  prm.enter_subsection("study");
  o.speeds = parse_double_list(prm.get("speeds"));
  o.end_times = parse_double_list(prm.get("end_times"));
  o.field_fractions = parse_double_list(prm.get("field_fractions"));
  require_distinct("study/field_fractions", o.field_fractions);
  o.realizations = unsigned(prm.get_integer("realizations"));
  o.seed = std::uint64_t(prm.get_integer("seed"));
  for (const auto& s : dealii::Utilities::split_string_list(prm.get("cases"), ','))
    if (!s.empty()) o.selected.push_back(s);
  o.naive = prm.get_bool("naive_average");
  o.all_as_ensembles = prm.get_bool("deterministic_as_ensembles");
  o.reference_file = prm.get("reference_file");
  std::tie(o.range_begin, o.range_end) = parse_realization_range(prm.get("realization_range"));
  o.range_set = !dealii::Utilities::trim(prm.get("realization_range")).empty();
  o.stage = prm.get("stage");
  o.body = dealii::Utilities::trim(prm.get("body"));
  o.loading = dealii::Utilities::trim(prm.get("loading"));
  o.ranks_per_realization = int(prm.get_integer("ranks_per_realization"));
  if (o.stage == "gather" && o.range_set)
    throw InvalidParameter("study/realization_range", prm.get("realization_range"),
                           "empty when study/stage = gather (a gather reads every realization)");
  if (o.reference_file == "none")
    o.reference_file.clear();
  else if (o.reference_file == "default")
    o.reference_file = default_reference_file();
  prm.leave_subsection();
  prm.enter_subsection("effective_model");
  {
    auto& e = o.effective;
    e.enabled = prm.get_bool("enabled");
    e.calibration.fitted.clear();
    for (const auto& s : dealii::Utilities::split_string_list(prm.get("fitted_parameters"), ','))
      e.calibration.fitted.push_back(
          effective_parameter_names.parse(s, "effective_model/fitted_parameters"));
    const auto targets = dealii::Utilities::split_string_list(prm.get("targets"), ',');
    auto has = [&](const char* t) {
      return std::find(targets.begin(), targets.end(), t) != targets.end();
    };
    e.calibration.use_histories = has("histories");
    e.calibration.use_wave_speed = has("wave_speed");
    e.calibration.use_bulk_front = has("bulk_front_speed");
    e.calibration.use_damage = has("damage");
    e.calibration_fraction = prm.get_double("calibration_fraction");
    e.calibration_speed = prm.get_double("calibration_speed");
    e.calibration.max_iterations = std::size_t(prm.get_integer("max_iterations"));
    if (e.enabled) e.calibration.validate();
  }
  prm.leave_subsection();
  prm.enter_subsection("output");
  o.plots = prm.get_bool("plots");
  prm.leave_subsection();
  prm.enter_subsection("debug");
  o.kill_after = std::size_t(prm.get_integer("sigkill_after_realizations"));
  prm.leave_subsection();
  if (!o.reference_file.empty()) {
    // a missing or foreign file would silently drop the paper column from every report
    std::ifstream in(o.reference_file);
    std::string line, header;
    while (in && std::getline(in, line))
      if (!line.empty() && line[0] != '#') {
        header = line;
        break;
      }
    if (!std::filesystem::is_regular_file(o.reference_file) || !in)
      throw InvalidParameter(
          "study/reference_file", o.reference_file,
          "an existing, readable CSV of the paper's tables, 'default', or 'none' (no "
          "paper column)");
    if (header.rfind("table,case,", 0) != 0 || header.find("wave_speed_m_s") == std::string::npos)
      throw InvalidParameter("study/reference_file", o.reference_file,
                             "a CSV with the header table,case,...,wave_speed_m_s (as "
                             "workflows/stochastic/data/reference-values.csv)");
  }
  require_distinct("study/speeds", o.speeds);
  require_distinct("study/cases", o.selected);
  if (o.end_times.size() != o.speeds.size())
    throw InvalidParameter("study/end_times", std::to_string(o.end_times.size()) + " values",
                           std::to_string(o.speeds.size()) +
                               " values (one per entry of study/speeds)");
  for (double v : o.speeds) require_in_range("study/speeds", v, 0., 2e4, true);
  for (double t : o.end_times) require_in_range("study/end_times", t, 0., 1., true);
  if (o.effective.enabled && o.effective.calibration_speed != 0. &&
      std::find(o.speeds.begin(), o.speeds.end(), o.effective.calibration_speed) == o.speeds.end())
    throw InvalidParameter("effective_model/calibration_speed",
                           format_double(o.effective.calibration_speed),
                           "0 or one of study/speeds");
  return o;
}
} // namespace periscale::workflows

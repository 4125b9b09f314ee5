// The impact workflow's parameters: the problem (impact_parameters.h) and the outputs.
#include "impact_workflow.h"

#include "periscale/core/errors.h"

#include <filesystem>
#include <iostream>

namespace periscale::workflows::impact {

namespace P = dealii::Patterns;
using dealii::ParameterHandler;

void declare(ParameterHandler& prm) {
  declare_impact_problem(prm);
  declare_problem_lists(prm);
  prm.enter_subsection("output");
  prm.declare_entry(
      "times", "1e-6, 25e-6, 50e-6, 100e-6, 250e-6", P::List(P::Double(0.), 0),
      "Snapshot times [s] (paper: 1, 25, 50, 100, 250, 1876 us at 100 m/s; "
      "about 15 us at 4000 m/s). Times past solver/end_time: the default ones are dropped "
      "with a note; one you set is an error (that snapshot would never be written).");
  prm.declare_entry("plots", "true", P::Bool(), "PNG figures (python3-matplotlib).");
  prm.declare_entry("energy_interval", "50", P::Integer(1),
                    "Steps between samples of the global checks (energies, momentum) in "
                    "energy.csv.");
  prm.declare_entry("checkpoint_interval", "500", P::Integer(0),
                    "Steps between checkpoints (0: none). Rerunning the same command resumes "
                    "from the last one.");
  prm.leave_subsection();
  prm.enter_subsection("ensemble");
  prm.declare_entry(
      "realizations", "0", P::Integer(0, 100000),
      "A problem of your own (problem/bodies) as a Monte Carlo study: this many realizations "
      "of its random heterogeneity (realization r drawn from (problem/seed, r) only: Strategy 1, "
      "eq. (30)) and the naive run (every random property at its mean: Strategy 2, eqs. "
      "(31)-(32)), their measures gathered with 95 % confidence intervals (ensemble*.csv, "
      "report.md). 0: one run of realization 0 with every output (snapshots, probes, ...).");
  prm.declare_entry("naive_average", "true", P::Bool(),
                    "With realizations > 0: also the naive run (naive.h5).");
  prm.declare_entry("realization_range", "", P::Anything(),
                    "Realizations [a, b) this job runs, as a:b (empty: all); the naive run "
                    "belongs to the range holding 0. Jobs with disjoint ranges share one output "
                    "folder; a gather (stage = gather, or any job's end) reads what is there.");
  prm.declare_entry("stage", "all", P::Selection("all|run|gather"),
                    "run: only this job's realizations; gather: only the ensemble tables and "
                    "report from the finished realization files; all: both.");
  prm.leave_subsection();
  prm.enter_subsection("debug");
  prm.declare_entry("sigkill_after_step", "0", P::Integer(0),
                    "Testing only: send SIGKILL to this process after this step (0: never), "
                    "unless the run resumed from a checkpoint.");
  prm.declare_entry("sigkill_after_realizations", "0", P::Integer(0),
                    "Testing only: an ensemble's process sends itself SIGKILL once it has "
                    "finished this many realizations (0: never).");
  prm.leave_subsection();
}

Setup parse(const App& app, ParameterHandler& prm) {
  Setup s;
  s.user_problem = has_user_problem(prm);
  static_cast<ImpactSetup&>(s) = parse_impact_problem(prm, true, !s.user_problem);
  if (s.user_problem) {
    const std::filesystem::path input = app.input_file();
    s.user =
        parse_user_problem(prm, input.empty() ? std::filesystem::current_path()
                                              : std::filesystem::absolute(input).parent_path());
  }
  prm.enter_subsection("output");
  s.output_times = parse_double_list(prm.get("times"));
  require_distinct("output/times", s.output_times); // two snapshots of one state
  s.plots = prm.get_bool("plots");
  s.checkpoint_interval = prm.get_integer("checkpoint_interval");
  s.energy_interval = prm.get_integer("energy_interval");
  prm.leave_subsection();
  prm.enter_subsection("debug");
  s.kill_after = prm.get_integer("sigkill_after_step");
  s.ensemble.kill_after = std::size_t(prm.get_integer("sigkill_after_realizations"));
  prm.leave_subsection();
  prm.enter_subsection("ensemble");
  s.ensemble.realizations = std::size_t(prm.get_integer("realizations"));
  s.ensemble.naive = prm.get_bool("naive_average");
  s.ensemble.stage = prm.get("stage");
  const std::string range = prm.get("realization_range");
  prm.leave_subsection();
  if (s.ensemble.realizations > 0) {
    if (!s.user_problem)
      throw InvalidParameter("ensemble/realizations", std::to_string(s.ensemble.realizations),
                             "0 for the paper's problem",
                             "its ensembles are the study workflows (uncorrelated_heterogeneity, "
                             "density_random_field, timestep_stability, pipeline)");
    bool random = false;
    for (const auto& h : s.user.heterogeneity) random = random || h.random();
    if (!random)
      throw InvalidParameter("ensemble/realizations", std::to_string(s.ensemble.realizations),
                             "0 for a problem without random heterogeneity",
                             "no body has a node_perturbation or a random_property: every "
                             "realization would be the same run");
  }
  if (!range.empty()) {
    const auto colon = range.find(':');
    std::size_t a = 0, b = 0;
    try {
      if (colon == std::string::npos) throw std::invalid_argument("no colon");
      std::size_t used = 0;
      a = std::stoul(range.substr(0, colon), &used);
      if (used != colon) throw std::invalid_argument("a");
      b = std::stoul(range.substr(colon + 1), &used);
      if (used != range.size() - colon - 1) throw std::invalid_argument("b");
    } catch (const std::exception&) {
      throw InvalidParameter("ensemble/realization_range", range,
                             "a:b with whole numbers a < b (realizations [a, b)), or empty");
    }
    if (a >= b || b > s.ensemble.realizations)
      throw InvalidParameter("ensemble/realization_range", range,
                             "a:b with a < b <= ensemble/realizations (" +
                                 std::to_string(s.ensemble.realizations) + ")");
    s.ensemble.range_begin = a;
    s.ensemble.range_end = b;
  } else {
    s.ensemble.range_end = s.ensemble.realizations;
  }
  {
    // a snapshot after the end would silently never be written: an error when the user asked
    // for it; the default times are cut to the run (with a note)
    std::vector<double> kept;
    for (double t : s.output_times) {
      if (t <= s.problem.end_time) {
        kept.push_back(t);
      } else if (app.origin("output/times") != "default") {
        require_in_range("output/times", t, 0., s.problem.end_time);
      }
    }
    if (kept.size() != s.output_times.size())
      std::cerr << "[impact] note: default output/times after solver/end_time dropped" << std::endl;
    s.output_times = kept;
  }
  return s;
}

} // namespace periscale::workflows::impact

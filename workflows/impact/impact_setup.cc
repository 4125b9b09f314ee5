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
  prm.enter_subsection("debug");
  prm.declare_entry("sigkill_after_step", "0", P::Integer(0),
                    "Testing only: send SIGKILL to this process after this step (0: never), "
                    "unless the run resumed from a checkpoint.");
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
  prm.leave_subsection();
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

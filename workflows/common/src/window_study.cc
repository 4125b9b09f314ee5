#include "periscale/workflows/window_study.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"

#include <iostream>

namespace periscale::workflows {

namespace P = dealii::Patterns;

std::vector<std::pair<std::size_t, std::size_t>> WindowEnsemble::jobs(std::size_t windows) const {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  for (std::size_t di = 0; di < deltas.size(); ++di)
    for (std::size_t r = 0; r < windows; ++r) out.push_back({di, r});
  return out;
}

void write_window_rows(h5::File& f, const std::vector<std::size_t>& deltas,
                       const std::vector<std::size_t>& windows, const std::string& note) {
  std::vector<double> delta_of, realization_of;
  for (std::size_t di = 0; di < deltas.size(); ++di)
    for (std::size_t r = 0; r < windows[di]; ++r) {
      delta_of.push_back(double(deltas[di]));
      realization_of.push_back(double(r));
    }
  f.write("/delta", delta_of, {"1", "window size delta = L/d of each window (row)"});
  f.write("/realization", realization_of,
          {"1", "realization index of each window within its delta" + note});
}

namespace {
void declare_ensemble(dealii::ParameterHandler& prm, const WindowEnsembleEntries& e) {
  prm.enter_subsection("study");
  prm.declare_entry("deltas", e.deltas, P::List(P::Integer(1), 1), e.deltas_doc);
  prm.declare_entry("realizations", e.realizations, P::Integer(1), e.realizations_doc);
  prm.declare_entry("seed", "2016", P::Integer(0), e.seed_doc);
  prm.declare_entry("boundary_conditions", e.boundary_conditions,
                    P::MultipleSelection(e.boundary_conditions_allowed), e.boundary_conditions_doc);
  prm.leave_subsection();
  prm.enter_subsection("output");
  prm.declare_entry("plots", "true", P::Bool(), "PNG figures (python3-matplotlib).");
  prm.leave_subsection();
}

WindowEnsemble parse_ensemble(dealii::ParameterHandler& prm, const WindowEnsembleEntries& e) {
  WindowEnsemble w;
  prm.enter_subsection("study");
  for (const auto& x : split_list(prm.get("deltas"))) w.deltas.push_back(std::stoul(x));
  w.realizations = std::size_t(prm.get_integer("realizations"));
  w.seed = std::uint64_t(prm.get_integer("seed"));
  w.boundary_conditions = split_list(prm.get("boundary_conditions"));
  prm.leave_subsection();
  prm.enter_subsection("output");
  w.plots = prm.get_bool("plots");
  prm.leave_subsection();
  const std::vector<double> dd(w.deltas.begin(), w.deltas.end());
  require_distinct("study/deltas", dd);
  require_nonempty("study/boundary_conditions", w.boundary_conditions.size(),
                   e.boundary_conditions);
  require_distinct("study/boundary_conditions", w.boundary_conditions);
  return w;
}
} // namespace

int run_window_study(int argc, char** argv, const WindowStudyDefinition& def) {
  MpiSession mpi(argc, argv, def.threads);
  App app(def.name, def.description);
  try {
    const auto declare = [&](dealii::ParameterHandler& prm) {
      declare_ensemble(prm, def.ensemble);
      def.declare(prm);
    };
    if (!app.parse(argc, argv, declare)) return 0;
    const WindowEnsemble ensemble = parse_ensemble(app.prm, def.ensemble);
    if (def.run(app, ensemble, mpi)) {
      h5::write_text_atomic(app.output("parameters.prm").string(), app.resolved_parameters());
      app.record_run_files();
    }
    return 0;
  } catch (const std::exception& e) {
    if (mpi.rank() == 0) std::cerr << app.name() << ": error: " << app.explain(e) << std::endl;
    return 1;
  }
}

} // namespace periscale::workflows

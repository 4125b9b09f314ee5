// A problem of the user's own (the `problem` section): the library's run_specimen with this
// workflow's observers (snapshots, progress, the debug kill) and its checkpoint.
#include "impact_workflow.h"

#include "periscale/core/errors.h"

#include <omp.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>

namespace periscale::workflows::impact {

using namespace periscale::peridynamics;

ImpactControl checkpoint_control(const App& app, const Setup& su, const std::string& signature) {
  ImpactControl ctl;
  ctl.checkpoint_path = app.output("checkpoint.h5").string();
  ctl.signature = signature;
  ctl.checkpoint_interval = su.checkpoint_interval;
  return ctl;
}

double peak_rss_mb_over_ranks() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  const double mine = double(r.ru_maxrss) / 1024.;
  double out = 0.;
  MPI_Reduce(&mine, &out, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
  return out;
}

SpecimenRun run_user_problem(const App& app, const Setup& su, const MpiSession& mpi,
                             const std::string& signature) {
  const bool root = mpi.rank() == 0;
  const ProblemRunSetup setup = problem_run_setup(su);
  const SpecimenProblem p = specimen_problem(setup);
  SpecimenRun run;
  std::unique_ptr<Progress> prog;
  bool resumed = false;
  ImpactObserver obs;
  obs.start = [&](System& sys, bool was_resumed) {
    resumed = was_resumed;
    run.lattice_nodes = sys.size();
    const std::size_t total = std::size_t(std::llround(p.end_time / sys.dt()));
    const std::size_t half_bonds = sys.half_bonds(); // collective
    if (root) {
      std::size_t present = 0;
      for (std::size_t i = 0; i < sys.size(); ++i) present += sys.active(i);
      std::cerr << "[impact] problem of " << p.bodies.size() << " bodies, " << p.boundaries.size()
                << " boundary conditions: " << present << " nodes (" << sys.size()
                << " in the bodies' lattice boxes), " << half_bonds
                << " half-bonds, dt = " << sys.dt() << " s (S = " << p.options.safety_factor
                << " x " << sys.stable_time_step() << " s), " << omp_get_max_threads()
                << " thread(s) x " << mpi.ranks() << " rank(s), kernel " << active_kernel_isa()
                << std::endl;
      if (resumed)
        std::cerr << "[impact] resumed from checkpoint at step " << sys.steps_done() << std::endl;
      prog = std::make_unique<Progress>("impact", total);
    }
  };
  obs.field = [&](const System& sys, std::size_t index) { write_snapshot(app, sys, index); };
  obs.step = [&](const System& sys) {
    if (prog) prog->update(sys.steps_done());
    if (su.kill_after && !resumed && sys.steps_done() == su.kill_after) kill(getpid(), SIGKILL);
  };
  ImpactControl ctl = checkpoint_control(app, su, signature);
  run.checkpoint_path = ctl.checkpoint_path;
  if (mpi.ranks() > 1) ctl.domain = MPI_COMM_WORLD;
  try {
    // the bodies' heterogeneity (before the pre-cracks): realization 0 of problem/seed
    BodySamplers samplers;
    run.result = run_specimen(
        p, [&](System& sys) { prepare_bodies(sys, setup, 0, samplers); }, obs, ctl);
  } catch (const InvalidParameter& e) { // named by the library: the section's entry
    throw e.renamed(problem_entry(su.user, e.parameter()));
  }
  if (prog) prog->finish();
  run.peak_rss_mb_ranks = peak_rss_mb_over_ranks(); // (collective)
  for (std::size_t k = 0; k < run.result.field_times.size(); ++k)
    run.snapshots.emplace_back(k, run.result.field_times[k]);
  return run;
}

} // namespace periscale::workflows::impact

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
                             const std::string& signature, const SpecimenJob& job) {
  // an ensemble's realization: this rank alone, quiet, no snapshots or checkpoint
  const bool root = job.single_run && mpi.rank() == 0;
  SpecimenProblem p;
  p.bodies = su.user.bodies;
  p.boundaries = su.user.boundaries;
  p.loads = su.user.loads;
  p.cracks = su.user.cracks;
  p.points = su.user.points;
  p.planes = su.user.planes;
  p.history_samples = su.user.history_samples;
  p.options = su.problem.options;
  p.end_time = su.problem.end_time;
  p.field_times = su.output_times; // (an ensemble's runs: the crack at these times)
  p.max_energy_growth = su.problem.max_energy_growth;
  p.energy_interval = su.energy_interval;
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
  if (job.single_run)
    obs.field = [&](const System& sys, std::size_t index) { write_snapshot(app, sys, index); };
  obs.step = [&](const System& sys) {
    if (prog) prog->update(sys.steps_done());
    if (job.single_run && su.kill_after && !resumed && sys.steps_done() == su.kill_after)
      kill(getpid(), SIGKILL);
  };
  ImpactControl ctl;
  if (job.single_run) {
    ctl = checkpoint_control(app, su, signature);
    run.checkpoint_path = ctl.checkpoint_path;
    if (mpi.ranks() > 1) ctl.domain = MPI_COMM_WORLD;
  }
  try {
    // the bodies' heterogeneity (before the pre-cracks): realization r of problem/seed, or every
    // random property at its mean (the naive run: Strategy 2, eqs. (31)-(32))
    std::vector<std::unique_ptr<HeterogeneitySampler>> own;
    auto& samplers = job.samplers ? *job.samplers : own;
    const auto prepare = [&](System& sys) {
      for (std::size_t b = 0; b < su.user.label_materials.size(); ++b)
        if (!su.user.label_materials[b].empty())
          apply_label_materials(sys, b, *p.bodies[b].shape, su.user.label_materials[b],
                                "body: " + p.bodies[b].name + "/label_materials");
      samplers.resize(su.user.heterogeneity.size());
      for (std::size_t b = 0; b < su.user.heterogeneity.size(); ++b) {
        const Heterogeneity& h = su.user.heterogeneity[b];
        if (h.node_perturbation <= 0. && h.fields.empty()) continue;
        if (job.realization < 0) {
          const std::size_t n = std::max<std::size_t>(1, su.ensemble.realizations);
          HeterogeneitySampler(h.naive_average(n), sys.bodies()[b], sys.options().spacing)
              .apply(sys, b, su.user.seed, 0);
          continue;
        }
        if (!samplers[b])
          samplers[b] =
              std::make_unique<HeterogeneitySampler>(h, sys.bodies()[b], sys.options().spacing);
        samplers[b]->apply(sys, b, su.user.seed, std::uint64_t(job.realization));
      }
    };
    run.result = run_specimen(p, prepare, obs, ctl);
  } catch (const InvalidParameter& e) { // named by the library: the section's entry
    throw e.renamed(problem_entry(su.user, e.parameter()));
  }
  if (prog) prog->finish();
  if (job.single_run) run.peak_rss_mb_ranks = peak_rss_mb_over_ranks(); // (collective)
  for (std::size_t k = 0; k < run.result.field_times.size(); ++k)
    run.snapshots.emplace_back(k, run.result.field_times[k]);
  return run;
}

} // namespace periscale::workflows::impact

// Workflow impact (paper Secs. 5-6, Figs. 8-10, homogeneous rows of Tables 2-5): a steel block
// hits a granite column; bond-based peridynamics with contact; tracers on the column's centre
// line give the wave speed the way the paper measures it; the Hugoniot of eq. (34) gives the
// shock speed to compare with; fragments tell whether the rear face spalls.
//
// Recipe:
//   1. read and validate parameters (nothing runs on invalid input);
//   2. build the two bodies on their lattices, compute the stable time step;
//   3. resume from the checkpoint if one matches these parameters;
//   4. step to the end time: tracers every step, snapshots at the output times, checkpoints;
//   5. measure: wave speed fit, impedance match and Hugoniot, fragments/spall, energy, momentum;
//   6. write HDF5+XDMF snapshots, CSV tables, figures, summary.json, report.md.
#include "impact_workflow.h"

#include "periscale/core/hdf5_io.h"
#include "periscale/workflows/mpi_session.h"

#include <omp.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>

using namespace periscale;
using namespace periscale::peridynamics;
using namespace periscale::workflows;
using namespace periscale::workflows::impact;

namespace {

// Steps 2-4: the one library driver (run_impact: bodies, stable step landing on end_time,
// resume, stepping) with this workflow's observers: snapshots, extra tracers, progress, and
// the checkpoint's extra datasets (the extra tracers' histories).
Run run_problem(const App& app, const Setup& su, const MpiSession& mpi,
                const std::string& signature) {
  const bool root = mpi.rank() == 0;
  ImpactProblem problem = su.problem;
  problem.field_times = su.output_times;
  problem.energy_interval = su.energy_interval;
  const std::size_t column = problem.target_body;
  Run run;
  auto& extra_nodes = run.extra_nodes;
  auto& extra = run.extra;
  auto& frags = run.fragments;
  bool& resumed = run.resumed;
  std::vector<double> saved_extra_times, saved_extra_data; // from a checkpoint
  std::unique_ptr<Progress> prog;
  ImpactObserver obs;
  obs.start = [&](System& sys, bool was_resumed) {
    resumed = was_resumed;
    run.first_step = sys.steps_done();
    const std::size_t total = static_cast<std::size_t>(std::llround(problem.end_time / sys.dt()));
    const std::size_t half_bonds = sys.half_bonds(); // collective
    if (root)
      std::cerr << "[impact] " << sys.size() << " nodes, " << half_bonds << " half-bonds, "
                << sys.stencil_size() << " stencil bonds per node, dt = " << sys.dt()
                << " s (S = " << problem.options.safety_factor << " x " << sys.stable_time_step()
                << " s, contact travel bound " << sys.kinematic_time_step() << " s), "
                << omp_get_max_threads() << " thread(s) x " << mpi.ranks() << " rank(s), kernel "
                << active_kernel_isa() << std::endl;
    if (resumed && root)
      std::cerr << "[impact] resumed from checkpoint at step " << sys.steps_done() << std::endl;
    if (!resumed) {
      for (const auto& p : su.extra_points) extra_nodes.push_back(sys.nearest_node(p));
      extra = Tracers(sys, extra_nodes);
      sys.share_nodes(extra_nodes); // (collective) held on every rank from now on
      if (!extra_nodes.empty()) extra.record(sys);
    } else {
      extra = Tracers(sys, extra_nodes);
      extra.restore(std::move(saved_extra_times), std::move(saved_extra_data));
    }
    if (root) prog = std::make_unique<Progress>("impact", total);
  };
  obs.step_nodes = [&](const System&) { return extra_nodes; };
  obs.field = [&](const System& sys, std::size_t index) { write_snapshot(app, sys, index); };
  obs.finish = [&](const System& sys) {
    const auto& b = sys.bodies()[column];
    frags = find_fragments(sys, b.origin[0] + (double(b.n[0]) - 1.5) * sys.options().spacing);
  };
  obs.step = [&](const System& sys) {
    if (!extra_nodes.empty()) extra.record(sys);
    if (prog) prog->update(sys.steps_done());
    if (su.kill_after && !resumed && sys.steps_done() == su.kill_after) kill(getpid(), SIGKILL);
  };
  ImpactControl ctl = checkpoint_control(app, su, signature);
  run.checkpoint_path = ctl.checkpoint_path;
  ctl.save_extra = [&](h5::File& f) {
    std::vector<double> nodes(extra_nodes.begin(), extra_nodes.end());
    f.write("/extra_tracer_nodes", nodes, {"1", "node index of each extra tracer"});
    if (!extra_nodes.empty()) {
      f.write("/extra_tracer_times", extra.times(), {"s", "time of each extra-tracer sample"});
      f.write("/extra_tracer_data", extra.raw(),
              {"m, m/s, m/s, m/s", "per sample, per extra tracer: x, v_x, |v_perp|, |v| "
                                   "(flattened)"});
    }
  };
  ctl.load_extra = [&](const h5::File& f) { // applied in obs.start, which has the System
    for (double v : f.read_doubles("/extra_tracer_nodes")) extra_nodes.push_back(std::size_t(v));
    if (!extra_nodes.empty()) {
      saved_extra_times = f.read_doubles("/extra_tracer_times");
      saved_extra_data = f.read_doubles("/extra_tracer_data");
    }
  };
  if (mpi.ranks() > 1) ctl.domain = MPI_COMM_WORLD;
  run.result = run_impact(problem, {}, obs, ctl);
  if (prog) prog->finish();
  run.peak_rss_mb_ranks = peak_rss_mb_over_ranks();
  // snapshots: every output time reached, at its actual time (also those written before a
  // resume: their times come back with the run's field records)
  for (std::size_t k = 0; k < run.result.field_times.size(); ++k)
    run.snapshots.emplace_back(k, run.result.field_times[k]);
  return run;
}

} // namespace

// `mpirun -np P impact` spreads the one run over P ranks (domain decomposition, bit-identical to
// one rank); rank 0 writes every output.
int main(int argc, char** argv) {
  MpiSession mpi(argc, argv);
  App app("impact", "bond-based peridynamic impact of steel on granite (paper Secs. 5-6)");
  app.declare_named = declare_problem_sections; // a problem of the user's own: body: NAME ...
  app.named_sections_help = problem_sections_help();
  return run_workflow(app, [&]() -> int {
    // 1. parameters (nothing runs on invalid input)
    if (!app.parse(argc, argv, declare)) return 0;
    const Setup su = parse(app, app.prm);
    if (su.threads > 0) omp_set_num_threads(su.threads);
    const bool root = mpi.rank() == 0;
    const auto& E = su.ensemble;
    if (root)
      h5::write_text_atomic(app.output(E.stage == "run"
                                           ? "parameters_run_" + std::to_string(E.range_begin) +
                                                 "_" + std::to_string(E.range_end) + ".prm"
                                           : std::string("parameters.prm"))
                                .string(),
                            app.resolved_parameters());
    // the checkpoint must match everything but the output/debug choices and the ensemble's job
    const std::string sig_text =
        strip_subsections(app.resolved_parameters(), {"output", "debug", "ensemble"});
    const std::string signature = std::to_string(fnv(sig_text)) + "-" + git_revision();
    if (su.user_problem && E.realizations > 0) { // Strategies 1 and 2 on the user's problem
      run_problem_ensemble(app, su, mpi, signature);
      return 0;
    }
    if (su.user_problem) { // the problem section's bodies, boundary conditions and probes
      const SpecimenRun run = run_user_problem(app, su, mpi, signature);
      if (!root) return 0;
      for (const auto& s : run.snapshots) app.adopt(snapshot_name(s.first));
      write_xdmf(app, run.snapshots, run.lattice_nodes, run.result.nodes);
      write_user_problem_outputs(app, su, run, mpi.ranks());
      std::filesystem::remove(run.checkpoint_path);
      std::filesystem::remove(peridynamics::previous_checkpoint_path(run.checkpoint_path));
      return 0;
    }
    // 2.-4. bodies, time step, resume, stepping
    const Run run = run_problem(app, su, mpi, signature);
    if (!root) return 0; // every rank holds the same result: rank 0 writes it
    // 5.-6. measurements and outputs
    for (const auto& s : run.snapshots) app.adopt(snapshot_name(s.first)); // (before a resume too)
    write_xdmf(app, run.snapshots, run.result.nodes);
    write_tables(app, su, run);
    write_summary_and_report(app, su, run, mpi.ranks());
    std::filesystem::remove(run.checkpoint_path); // complete: the checkpoint has done its job
    std::filesystem::remove(peridynamics::previous_checkpoint_path(run.checkpoint_path));
    return 0;
  });
}

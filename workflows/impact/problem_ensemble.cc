// A problem of the user's own as a Monte Carlo study (ensemble/): Strategy 1, the ensemble of
// the specimen's responses over realizations of its random heterogeneity (eq. (30)), beside
// Strategy 2, the response of the naive-averaged specimen (eqs. (31)-(32)), for what a
// laboratory reports of a specimen: peak reactions, damage, broken bonds, probe speeds, crack
// length, dissipated energy, and the mean load-time curve.
#include "impact_workflow.h"

#include "periscale/core/errors.h"
#include "periscale/core/hash.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/randomfields/statistics.h"
#include "periscale/workflows/csv.h"

#include <mpi.h>
#include <omp.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace periscale::workflows::impact {

using namespace periscale::peridynamics;
namespace fs = std::filesystem;

namespace {

std::string fmt(double x) {
  std::ostringstream o;
  o << std::setprecision(6) << x;
  return o.str();
}

} // namespace

ProblemRunSetup problem_run_setup(const Setup& su) {
  ProblemRunSetup s;
  s.problem = su.user;
  s.options = su.problem.options;
  s.end_time = su.problem.end_time;
  s.field_times = su.output_times; // (an ensemble's runs: the crack at these times)
  s.max_energy_growth = su.problem.max_energy_growth;
  s.energy_interval = su.energy_interval;
  s.realizations = std::max<std::size_t>(1, su.ensemble.realizations);
  return s;
}

void run_problem_ensemble(const App& app, const Setup& su, const MpiSession& mpi,
                          const std::string& signature) {
  const EnsembleSetup& E = su.ensemble;
  const UserProblem& up = su.user;
  const std::size_t N = E.realizations;
  const bool root = mpi.rank() == 0;
  // the physics key: the single run's signature less its git revision (a rebuild alone keeps
  // the finished realizations; the revision is recorded in each file)
  EnsembleFolder folder{app.output_dir(), signature.substr(0, signature.find('-')), N, E.naive};
  const ProblemRunSetup setup = problem_run_setup(su);
  if (root) fs::create_directories(app.output("realizations"));
  MPI_Barrier(MPI_COMM_WORLD);
  // threads: an explicit solver/threads wins; otherwise the ranks of a node share its cores
  // (each run is one rank's own)
  if (su.threads == 0) {
    MPI_Comm node;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, mpi.rank(), MPI_INFO_NULL, &node);
    int node_ranks = 1;
    MPI_Comm_size(node, &node_ranks);
    MPI_Comm_free(&node);
    if (node_ranks > 1) omp_set_num_threads(std::max(1, omp_get_num_procs() / node_ranks));
  }

  // 1. this job's runs: realizations [begin, end) and the naive run (with the range holding 0),
  // round robin over the ranks, each rank alone; finished files are skipped (resume)
  std::vector<long> jobs;
  if (E.stage != "gather") {
    if (E.naive && E.range_begin == 0) jobs.push_back(-1);
    for (std::size_t r = E.range_begin; r < E.range_end; ++r) jobs.push_back(long(r));
  }
  std::vector<long> todo;
  for (long r : jobs)
    if (!folder.done(up, r)) todo.push_back(r);
  if (root)
    std::cerr << "[impact] ensemble of " << N << " realization(s)" << (E.naive ? " + naive" : "")
              << ": " << jobs.size() << " run(s) in this job, " << jobs.size() - todo.size()
              << " already done; " << mpi.ranks() << " rank(s)" << std::endl;
  BodySamplers samplers;
  std::size_t finished_here = 0;
  for (std::size_t k = 0; k < todo.size(); ++k) {
    if (int(k % std::size_t(mpi.ranks())) != mpi.rank()) continue;
    const long r = todo[k];
    const SpecimenResult res = run_problem_realization(setup, r, samplers);
    folder.write(up, r, res, app.resolved_parameters(), up.seed);
    std::cerr << "[impact] "
              << (r < 0 ? std::string("naive run") : "realization " + std::to_string(r))
              << " done in " << fmt(res.seconds) << " s (rank " << mpi.rank() << ")" << std::endl;
    if (E.kill_after && ++finished_here == E.kill_after) kill(getpid(), SIGKILL);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  if (!root || E.stage == "run") return;

  // 2. the gather (rank 0): every finished realization of the plan, whichever job ran it
  const EnsembleGather g = gather_ensemble(folder, up);
  const auto& names = g.measures;
  const auto& stats = g.stats;
  const auto& missing = g.missing;
  const bool have_naive = g.have_naive;
  const std::size_t M = names.size(), n = g.found;
  const double seconds = g.seconds;
  std::vector<std::string> measures, missing_json;
  for (std::size_t j = 0; j < M; ++j)
    measures.push_back(json_object({{"name", json_string(names[j].name)},
                                    {"units", json_string(names[j].units)},
                                    {"n", json_number(double(stats[j].n))},
                                    {"mean", json_number(stats[j].mean)},
                                    {"sd", json_number(stats[j].sd)},
                                    {"ci95_half_width", json_number(stats[j].ci95)},
                                    {"naive", json_number(g.naive[j])}}));
  for (const auto& m : missing) missing_json.push_back(json_string(m));
  h5::write_text_atomic(
      app.output("summary.json").string(),
      json_object({{"workflow", json_string("impact")},
                   {"problem", json_string("user-defined (problem/ section), ensemble")},
                   {"git_revision", json_string(git_revision())},
                   {"realizations_planned", json_number(double(N))},
                   {"realizations_found", json_number(double(n))},
                   {"naive_run", have_naive ? "true" : "false"},
                   {"missing", json_array(missing_json)},
                   {"seed", json_number(double(up.seed))},
                   {"seconds_per_realization", json_number(n ? seconds / double(n) : NAN)},
                   {"measures", json_array(measures)}}) +
          "\n");
  std::ostringstream md;
  md << "# impact: an ensemble of a problem of your own\n\n"
     << "Posed by the `problem` section of "
     << (app.input_file().empty() ? "the command line" : app.input_file())
     << " (parameters.prm has every value): " << n << " of " << N
     << " realizations of the bodies' random heterogeneity (realization r seeded by (seed "
     << up.seed << ", r) only: the same numbers on any rank or thread count), Strategy 1 "
     << "(eq. (30)), beside the naive run (every random property at its mean, Strategy 2, eqs. "
        "(31)-(32))"
     << (have_naive ? "" : ": not run") << ". "
     << "The paper (Demmie & Ostoja-Starzewski 2016) has no values for this problem.\n\n";
  for (std::size_t b = 0; b < up.bodies.size(); ++b)
    md << "- body " << up.bodies[b].name << ": "
       << (up.heterogeneity[b].random() ? up.heterogeneity[b].describe()
                                        : std::string("no random heterogeneity"))
       << "\n";
  md << "\n| measure | units | n | ensemble mean | 95 % CI of the mean | SD | naive run | "
        "(naive - mean) / s.e. |\n|---|---|---|---|---|---|---|---|\n";
  for (std::size_t j = 0; j < M; ++j) {
    const double nv = g.naive[j];
    md << "| " << names[j].name << " | " << names[j].units << " | " << stats[j].n << " | "
       << fmt(stats[j].mean) << " | ± " << fmt(stats[j].ci95) << " | " << fmt(stats[j].sd) << " | "
       << fmt(nv) << " | " << fmt(naive_minus_mean_in_se(nv, stats[j])) << " |\n";
  }
  md << "\n" << ensemble_report_notes(missing);
  md << "- " << fmt(n ? seconds / double(n) : NAN) << " s per realization\n\n"
     << "Files: ensemble.csv (every realization's measures), ensemble_summary.csv (mean, SD, CI, "
        "naive), ensemble_load_time.csv (mean |reaction| of each condition with its 95 % band "
        "and the naive run's), realizations/ and naive.h5 (each run's measures and reaction "
        "history).\n";
  h5::write_text_atomic(app.output("report.md").string(), md.str());
}

} // namespace periscale::workflows::impact

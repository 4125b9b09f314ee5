#pragma once
// The impact workflow's pieces (main.cc is the recipe): its parameters, the run with the
// workflow's observers (snapshots, extra tracers, progress), and the outputs.
#include "periscale/peridynamics/impact_run.h"
#include "periscale/peridynamics/measurements.h"
#include "periscale/peridynamics/system.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/impact_parameters.h"
#include "periscale/workflows/mpi_session.h"
#include "periscale/workflows/problem_ensemble.h"
#include "periscale/workflows/problem_parameters.h"

#include <deal.II/base/parameter_handler.h>

#include <cstddef>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace periscale::workflows::impact {

// ---- parameters (impact_setup.cc) -----------------------------------------------------------
// ensemble/: a problem of the user's own as a Monte Carlo study (problem_ensemble.cc)
struct EnsembleSetup {
  std::size_t realizations = 0; // 0: one run of realization 0, every output
  bool naive = true;
  std::size_t range_begin = 0, range_end = 0; // this job's realizations [begin, end)
  std::string stage = "all";                  // all | run | gather
  std::size_t kill_after = 0;                 // debug: SIGKILL after this many realizations
};

struct Setup : ImpactSetup {
  std::vector<double> output_times; // snapshot times [s], none past the end time
  bool plots = true;
  std::size_t checkpoint_interval = 0, kill_after = 0, energy_interval = 50;
  bool user_problem = false; // problem/bodies given: `user` is the problem, not the paper's
  UserProblem user;
  EnsembleSetup ensemble;
};
void declare(dealii::ParameterHandler& prm);
// The parameters as read; default snapshot times past the end time dropped with a note, one
// the user set there is an error.
Setup parse(const App& app, dealii::ParameterHandler& prm);

// ---- what the workflow adds to the library's run (main.cc) ----------------------------------
struct Run {
  peridynamics::ImpactResult result;
  std::vector<std::size_t> extra_nodes; // nearest nodes to tracers/extra_points
  peridynamics::Tracers extra;          // their histories
  std::vector<peridynamics::Fragment> fragments;
  std::vector<std::pair<std::size_t, double>> snapshots; // (output index, actual time)
  bool resumed = false;
  std::size_t first_step = 0;    // the step this process started from
  double peak_rss_mb_ranks = 0.; // the largest peak resident set of any rank [MB]
  std::string checkpoint_path;
};

// ---- a problem of the user's own (problem_run.cc, problem_outputs.cc) ----------------------
struct SpecimenRun {
  peridynamics::SpecimenResult result;
  std::vector<std::pair<std::size_t, double>> snapshots; // (output index, actual time)
  std::size_t lattice_nodes = 0;                         // (removed nodes of shapes included)
  double peak_rss_mb_ranks = 0.;
  std::string checkpoint_path;
};
// the run's checkpoint (OUTPUT/checkpoint.h5, output/checkpoint_interval) under the signature
peridynamics::ImpactControl checkpoint_control(const App& app, const Setup& su,
                                               const std::string& signature);
// the largest peak resident set of any rank [MB], on rank 0 (collective)
double peak_rss_mb_over_ranks();
// The problem section's single run: snapshots, checkpoint and domain decomposition over every
// rank.
SpecimenRun run_user_problem(const App& app, const Setup& su, const MpiSession& mpi,
                             const std::string& signature);
// What a run of the problem needs (the problem sections, solver options, end and output times).
ProblemRunSetup problem_run_setup(const Setup& su);
// A problem of the user's own as an ensemble (ensemble/realizations > 0): this job's
// realizations round robin over the ranks, each rank alone, each finished one a file under
// realizations/ (resumable), then on rank 0 the gather: ensemble.csv, ensemble_summary.csv,
// ensemble_load_time.csv, summary.json, report.md.
void run_problem_ensemble(const App& app, const Setup& su, const MpiSession& mpi,
                          const std::string& signature);
// load_time.csv, probes.csv, planes.csv, damage.csv, energy.csv, crack.h5, summary.json,
// report.md (rank 0)
void write_user_problem_outputs(const App& app, const Setup& su, const SpecimenRun& run, int ranks);

// ---- outputs (impact_outputs.cc: snapshots and tables; impact_report.cc) --------------------
std::string snapshot_name(std::size_t index);
// one output time's snapshot, written collectively by the ranks (parallel HDF5)
void write_snapshot(const App& app, const peridynamics::System& s, std::size_t index);
// cells: the present nodes (0: all `nodes`; a shaped body's box holds removed ones)
void write_xdmf(const App& app, const std::vector<std::pair<std::size_t, double>>& snaps,
                std::size_t nodes, std::size_t cells = 0);
// arrival_times.csv, tracer_velocity.csv, fragments.csv, energy.csv, extra_tracers.csv
void write_tables(const App& app, const Setup& su, const Run& run);
// summary.json, the figures, report.md (rank 0)
void write_summary_and_report(const App& app, const Setup& su, const Run& run, int ranks);

} // namespace periscale::workflows::impact

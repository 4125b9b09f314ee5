#pragma once
// Strategies 1 and 2 on a problem of the user's own (problem_parameters.h): realization r of its
// bodies' random heterogeneity (eq. (30)) and the naive run (every random property at its mean,
// eqs. (31)-(32)), each run one resumable file of its measures and reaction history, and the
// gather of a folder of such files into the ensemble tables. The impact workflow's ensemble/
// section and the study workflows on a problem file (study/body, study/loading) share it.
#include "periscale/peridynamics/heterogeneity.h"
#include "periscale/peridynamics/specimen_run.h"
#include "periscale/randomfields/statistics.h"
#include "periscale/workflows/problem_parameters.h"

#include <mpi.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace periscale::workflows {

// A run of a user problem: the problem sections and what the workflow's other sections add.
struct ProblemRunSetup {
  UserProblem problem;
  peridynamics::SolverOptions options;
  double end_time = 1e-5;          // [s]
  std::vector<double> field_times; // crack snapshots [s]
  double max_energy_growth = 0.02;
  std::size_t energy_interval = 100;
  // the ensemble size N: the naive run's mean of per-realization HDF5 fields is over r < N
  std::size_t realizations = 1;
};
peridynamics::SpecimenProblem specimen_problem(const ProblemRunSetup& s);

// Before the pre-cracks: the label materials, then every body's heterogeneity, realization r of
// problem.seed (r >= 0) or every random property at its mean (r = -1). samplers keeps one
// sampler per body from run to run (a correlated field's embedding is set up once).
using BodySamplers = std::vector<std::unique_ptr<peridynamics::HeterogeneitySampler>>;
void prepare_bodies(peridynamics::System& sys, const ProblemRunSetup& s, long realization,
                    BodySamplers& samplers);

// One run of an ensemble: realization r (-1: naive) on `domain` (MPI_COMM_NULL: this rank
// alone), no snapshots, no checkpoint. A library error about a body or boundary names its
// section's entry ("body: disc/shape").
peridynamics::SpecimenResult run_problem_realization(const ProblemRunSetup& s, long realization,
                                                     BodySamplers& samplers,
                                                     MPI_Comm domain = MPI_COMM_NULL);

// The scalar measures of a run, in a fixed order given by the problem: the peak |reaction| of
// every boundary condition, final damage and broken bonds per body, final and peak speed of
// point probes, peak mean speed on planes, crack-tip distances, the dissipated energy fraction.
struct EnsembleMeasure {
  std::string name, units, what;
};
std::vector<EnsembleMeasure> ensemble_measures(const UserProblem& up);
std::vector<double> ensemble_values(const UserProblem& up, const peridynamics::SpecimenResult& r);
// The largest |v| over `samples` history samples of the 3-vectors at data[s * stride + offset].
double peak_magnitude(const std::vector<double>& data, std::size_t samples, std::size_t stride,
                      std::size_t offset);

// One ensemble's folder: realizations/rNNNNN.h5 and naive.h5 under dir, each keyed by the
// physics text (the runs' inputs; not the git revision, which each file records).
struct EnsembleFolder {
  std::filesystem::path dir;
  std::string physics;
  std::size_t realizations = 0;
  bool naive = true;
  std::string file(long r) const; // relative to dir
  std::string signature(long r) const;
  // a finished run of this folder's signature with the problem's measures
  bool done(const UserProblem& up, long r) const;
  void write(const UserProblem& up, long r, const peridynamics::SpecimenResult& res,
             const std::string& parameters, std::uint64_t seed) const;
};

struct EnsembleGather {
  std::vector<EnsembleMeasure> measures;
  std::vector<randomfields::EnsembleSummary> stats; // per measure, over its finite values
  std::vector<double> naive;                        // per measure (NaN: no naive run)
  bool have_naive = false;
  std::size_t found = 0;
  std::vector<std::string> missing; // runs of the plan without a finished file (relative)
  double seconds = 0.;              // of the finished realizations, summed
  double seconds_per_realization() const { return found ? seconds / double(found) : NAN; }
};
// Reads the folder's finished runs and writes ensemble.csv, ensemble_summary.csv and (with
// boundary conditions) ensemble_load_time.csv into it. deterministic_naive: no naive run is
// planned because every realization is the same run: realization 0 stands for it.
EnsembleGather gather_ensemble(const EnsembleFolder& folder, const UserProblem& up,
                               bool deterministic_naive = false);
// report.md's reading of (naive - mean) / s.e. and the list of missing runs (Markdown)
std::string ensemble_report_notes(const std::vector<std::string>& missing);
// (naive - mean) / stderr; NaN where the ensemble does not vary
double naive_minus_mean_in_se(double naive, const randomfields::EnsembleSummary& s);

} // namespace periscale::workflows

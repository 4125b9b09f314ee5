#pragma once
// Internal to periscale_stochastic: the state a study's stages share (plan, run, gather, report)
// and the names of its files; study.cc runs the stages, study_report.cc writes report.md.
#include "periscale/workflows/app.h"
#include "periscale/workflows/problem_ensemble.h"
#include "periscale/workflows/study.h"

#include "periscale/peridynamics/effective_model.h"

#include "case_statistics.h"

#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace periscale::workflows::detail {

using peridynamics::HeterogeneitySampler;
using peridynamics::ImpactProblem;

// Strategy 3 (effective_model/): the calibration's options and the study's split.
struct EffectiveOptions {
  bool enabled = false;
  peridynamics::CalibrationOptions calibration;
  double calibration_fraction = 0.5;
  double calibration_speed = 0.; // [m/s]; 0: the first speed
};

// One case's Strategy 3: the calibration and, per speed, the three strategies' observables.
struct EffectiveCheck {
  std::size_t v = 0; // speed index
  std::string role;  // "calibration set", "check set" or "other speed"
  std::size_t n = 0; // realizations compared with
  peridynamics::CalibrationTarget ensemble;
  randomfields::EnsembleSummary wave, front, damage; // of the set (mean, 95 % CI)
  peridynamics::Observables naive, effective;
  bool has_naive = false;
  double effective_seconds = 0.; // the effective model's run at this speed [s]
  std::vector<double> history_time;
};
struct EffectiveCase {
  std::size_t c = 0, v = 0; // case, calibration speed index
  peridynamics::CalibrationResult fit;
  std::vector<EffectiveCheck> checks;
  double seconds_per_realization = NAN, naive_seconds = NAN;
  std::size_t realizations = 0; // of the ensemble at the calibration speed
  std::string error;            // a calibration that could not be made
};

struct Options {
  std::vector<double> speeds, end_times, field_fractions;
  unsigned realizations = 8;
  std::uint64_t seed = 20161;
  std::vector<std::string> selected;
  bool naive = true, all_as_ensembles = false, plots = true;
  EffectiveOptions effective;
  std::string reference_file;
  std::size_t kill_after = 0;
  // ranks that share one run (its domain decomposition); groups of this size take the runs
  int ranks_per_realization = 1;
  // realizations [range_begin, range_end) run in this job (the naive run and deterministic
  // cases belong to the range holding 0); stage: run and/or gather
  std::size_t range_begin = 0, range_end = std::numeric_limits<std::size_t>::max();
  bool range_set = false;
  std::string stage = "all";
  std::string body, loading; // a problem file: the cases' body, what the speeds set
  bool runs() const { return stage != "gather"; }
  bool gathers() const { return stage != "run"; }
  bool in_range(long r) const {
    const std::size_t k = std::size_t(std::max(0L, r));
    return k >= range_begin && k < range_end;
  }
};

// Bump when the layout or meaning of a realization file changes: files of another format are
// recomputed. Physics changes that should invalidate finished realizations bump it too; a
// rebuild alone (a new git revision) does not (issue 13: realization files are keyed by their
// physics inputs, the revision is only recorded).
constexpr const char* result_format = "f3"; // f3: + bulk_front_speed_m_s

// "a:b" -> [a, b); empty -> everything.
// One unit of work: a realization (r >= 0) or the naive run (r = -1) of a case at a speed.
struct Job {
  std::size_t c = 0, v = 0;
  long r = 0;
  std::string file, signature;
};

// file names of a run: v<speed>, realizations/<case>_v<speed>_r<00000>.h5, naive/<case>_v<speed>.h5
std::string speed_key(double v);
std::string job_file(const StudyCase& c, double v, long r);
// a finished run's file: present, readable, of this signature
bool done(const std::string& path, const std::string& signature);

// Everything the stages of one study share: each stage reads and writes only this (no stage
// reaches into another's locals), so a job can stop after any stage (study/stage).
struct StudyRun {
  StudyRun(App& a, const StudyDefinition& d, int r, int n) : app(a), def(d), rank(r), ranks(n) {}
  App& app;
  const StudyDefinition& def;
  int rank = 0, ranks = 1;
  // groups of ranks that share a run (study/ranks_per_realization): this rank's group, its
  // rank in it, the number of groups and the group's communicator (MPI_COMM_NULL: alone)
  int group = 0, group_rank = 0, groups = 1;
  MPI_Comm group_comm = MPI_COMM_NULL; // freed at the end of run (before MPI_Finalize)
  // plan
  ImpactSetup base;
  Options opt;
  std::vector<StudyCase> cases;
  std::vector<std::unique_ptr<HeterogeneitySampler>> samplers, naive_samplers;
  std::function<ImpactProblem(const StudyCase&, std::size_t)> problem_for; // case, speed index
  std::vector<Job> jobs;         // cases x speeds x realizations and the naive runs
  std::vector<std::size_t> n_of; // realizations per case
  std::vector<std::size_t> mine; // this job's jobs (its realization range)
  std::size_t todo = 0, todo_here = 0;
  std::string params; // resolved parameters
  // gather -> report
  std::map<std::pair<std::size_t, std::size_t>, CaseStats> stats; // (case, speed)
  std::vector<std::string> missing; // runs of the plan without a finished file
  std::set<std::string> revisions;  // git revisions that computed the gathered runs
  std::string field_differences_csv;
  bool figures = false;
  // a problem file (problem/bodies; study_problem.cc): the user's problem, the body the cases
  // set, what the speeds set (a body's initial speed or a velocity boundary condition's), and
  // per (case, speed) its ensemble folder and gathered measures
  bool user_problem = false;
  UserProblem user;
  std::size_t body = 0;
  std::vector<std::size_t> loading_bodies, loading_boundaries;
  std::map<std::pair<std::size_t, std::size_t>, EnsembleFolder> folders;
  std::map<std::pair<std::size_t, std::size_t>, EnsembleGather> problem_stats;
  std::map<std::pair<std::size_t, std::size_t>, bool> problem_random; // any body random

  // the stages, in order (below)
  void plan();
  void plan_user_problem();                            // the problem file, in plan
  void plan_problem_jobs(const std::string& base_sig); // its jobs, in plan
  ProblemRunSetup problem_setup(const StudyCase* c, std::size_t v) const; // case, speed index
  peridynamics::SpecimenResult run_problem_job(const Job& j, BodySamplers& samplers);
  void gather_problem();
  void report_problem() const;
  void run();
  void gather();
  std::vector<EffectiveCase> effective_cases; // Strategy 3 (every rank holds them alike)
  void effective();                           // after the gather, on every rank
  void report() const;
  void effective_report(std::ostringstream& md) const;
  void discretization_note(std::ostringstream& md) const;
  void toughness_table(std::ostringstream& md, std::size_t v) const;
  void bulk_front_table(std::ostringstream& md, std::size_t v) const;
};

// what a study definition's hooks see of the run
StudyContext context(const StudyRun& S);

// study_parameters.cc: the study/ section (and a StudyDefinition's own entries)
void declare_study(dealii::ParameterHandler& prm, const StudyDefinition& def);
Options parse_study(dealii::ParameterHandler& prm);

} // namespace periscale::workflows::detail

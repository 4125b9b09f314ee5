#pragma once
// Monte Carlo impact studies (paper Sec. 5.2, eqs. (30)-(32); Sec. 6). A study is a list of
// cases (heterogeneities) x impact speeds. For each:
//   Strategy 1 (ensemble): N realizations, realization r seeded by (study seed, r) only, each
//     solved by the impact solver; ensemble mean, SD and 95 % CI of the responses;
//   Strategy 2 (naive averaging): one deterministic run with every random property replaced by
//     its mean (Heterogeneity::naive_average()).
// Realizations are spread over MPI ranks (round robin, so the results do not depend on the
// number of ranks) and over OpenMP threads within a rank. Every finished realization is one
// HDF5 file under realizations/ (written to a temporary name, then renamed), so re-running the
// same command resumes: finished realizations are skipped; a killed ensemble loses only the
// realizations in flight. Rank 0 then gathers everything into ensemble.h5, the tables beside
// the paper's, the figures and report.md.
#include "periscale/peridynamics/heterogeneity.h"
#include "periscale/workflows/impact_parameters.h"

#include <deal.II/base/parameter_handler.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace periscale::workflows {

struct StudyCase {
  std::string name;  // key in file names, CSV and HDF5 (letters, digits, '_', '.')
  std::string label; // for tables and figures
  peridynamics::Heterogeneity heterogeneity;
  std::optional<double> safety_factor; // set: overrides solver/safety_factor for this case
  // Row of reference-values.csv to compare with: its `case` column, and the Weibull shapes.
  std::string paper_case, paper_m_K, paper_m_s0;
  std::string paper_density_sd; // density study: the SD column ("" for homogeneous)
  std::vector<double> speeds;   // run only at these impact speeds [m/s] (empty: all)
  bool runs_at(double v) const {
    return speeds.empty() || std::find(speeds.begin(), speeds.end(), v) != speeds.end();
  }
};

// What a study workflow's own stages see of the run (study.cc's StudyRun holds the rest).
struct StudyContext {
  std::string output_dir;
  int rank = 0, ranks = 1; // MPI_COMM_WORLD
  dealii::ParameterHandler* prm = nullptr;
  const ImpactSetup* base = nullptr; // the parsed impact problem
  bool plots = true;
};

// One gathered row of the study table (a case at an impact speed), for extra_report.
struct StudyRow {
  std::string case_name, label;
  double impact_speed = 0.; // [m/s]
  std::size_t realizations = 0;
  double wave_speed_mean = NAN, wave_speed_ci95 = NAN, naive_wave_speed = NAN; // [m/s]
};

// A study runs in stages over an explicit context: plan (the workflow's `prepare` stage, then
// its cases x speeds x realizations, validated), run (any subset: study/realization_range, any
// ranks), gather (statistics, ensemble.h5, tables from the files present), report.
struct StudyDefinition {
  std::string name, description;
  std::string default_speeds = "100, 4000";
  std::string default_end_times = "250e-6, 15e-6";
  std::string default_field_fractions = "0.4, 1";
  std::string default_cases = "all";
  unsigned default_realizations = 8;
  std::vector<int> paper_tables;            // tables of reference-values.csv to compare with
  std::vector<std::string> toughness_cases; // cases the paper says show no rear spall
  bool compare_cases_fields = false;        // timestep study: largest field differences
  bool naive_by_default = true;
  std::function<void(dealii::ParameterHandler&)> declare;
  // Optional: the workflow's own parameters, checked on every rank before the plan's cases
  // (the pipeline's window parameters): nothing costly, so any bad entry stops the run first.
  std::function<void(const StudyContext&)> prepare;
  // Optional: the workflow's own computation, on every rank once the whole plan is checked and
  // before the cases' samplers are set up (the pipeline's window stage: the bound fields the
  // cases read).
  std::function<void(const StudyContext&)> prepare_fields;
  std::function<std::vector<StudyCase>(dealii::ParameterHandler&, const ImpactSetup&)> cases;
  // Optional (rank 0, after the gather): more Markdown for report.md (e.g. the pipeline's
  // window-stage results and bracketing table), from the gathered rows.
  std::function<std::string(const StudyContext&, const std::vector<StudyRow>&)> extra_report;
};

// The paper's wave speed [m/s] for a case at an impact speed from reference-values.csv, the
// rows of `tables` matching the case's paper_case / Weibull shapes / density SD ("" columns
// match empty); NaN if no row (or no file). The installed table: default_reference_file().
double paper_value(const std::string& file, const StudyCase& c, double speed,
                   const std::vector<int>& tables);
std::string default_reference_file();

// The whole study: parameters (rank 0 reports errors), jobs over ranks, gather, outputs.
int run_study(int argc, char** argv, const StudyDefinition& def);

// A generic property field section ("custom_field": any property from any randomfields model
// and marginal, correlated or not, or from an HDF5 array on the column lattice), shared by the
// studies; parse returns no case when it is disabled.
void declare_custom_field(dealii::ParameterHandler& prm);
std::vector<StudyCase> parse_custom_field(dealii::ParameterHandler& prm);

} // namespace periscale::workflows

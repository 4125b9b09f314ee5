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

// Bump when a realization file's layout or meaning changes: files of another format are rerun.
constexpr const char* ensemble_format = "e1";

struct Measure {
  std::string name, units, what;
};

// The scalar measures of one run, in a fixed order given by the problem.
std::vector<Measure> measures_of(const UserProblem& up) {
  std::vector<Measure> m;
  for (const auto& c : up.boundaries)
    m.push_back({c.name + "_peak_reaction_N", "N", "largest |reaction| of " + c.name});
  for (const auto& b : up.bodies) {
    m.push_back({b.name + "_damage", "1", "mean damage of " + b.name + " at the end"});
    m.push_back({b.name + "_broken_bonds", "1", "broken half-bonds of " + b.name + " at the end"});
  }
  for (std::size_t k = 0; k < up.points.size(); ++k)
    if (up.point_probe_of[k] == up.points[k].name) { // point probes (not a line's points)
      m.push_back({up.points[k].name + "_final_speed_m_s", "m/s",
                   "speed of probe " + up.points[k].name + " at the end"});
      m.push_back({up.points[k].name + "_peak_speed_m_s", "m/s",
                   "largest speed of probe " + up.points[k].name});
    }
  for (const auto& p : up.planes)
    m.push_back(
        {p.name + "_peak_speed_m_s", "m/s", "largest mass-weighted mean speed on plane " + p.name});
  for (const auto& c : up.crack_tips)
    m.push_back({c.name + "_tip_m", "m",
                 "crack-tip distance along " + c.name + " at the last output time (NaN: none)"});
  m.push_back({"dissipated_energy_fraction", "1",
               "-(E - E0 - W) / max(E0, |W|): what fracture, plasticity and contact dissipated"});
  return m;
}

double norm3(const double* v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

std::vector<double> values_of(const UserProblem& up, const SpecimenResult& r) {
  const std::size_t S = r.times.size(), B = up.boundaries.size(), nb = up.bodies.size(),
                    Q = up.points.size(), NP = up.planes.size();
  std::vector<double> v;
  for (std::size_t c = 0; c < B; ++c) v.push_back(peak_magnitude(r.reactions, S, B * 3, c * 3));
  for (std::size_t b = 0; b < nb; ++b) {
    v.push_back(S ? r.body_damage[(S - 1) * nb + b] : NAN);
    v.push_back(S ? r.body_broken[(S - 1) * nb + b] : NAN);
  }
  for (std::size_t k = 0; k < Q; ++k) {
    if (up.point_probe_of[k] != up.points[k].name) continue;
    v.push_back(S ? norm3(&r.point_data[((S - 1) * Q + k) * 6 + 3]) : NAN);
    v.push_back(peak_magnitude(r.point_data, S, Q * 6, k * 6 + 3));
  }
  for (std::size_t p = 0; p < NP; ++p)
    v.push_back(peak_magnitude(r.plane_velocity, S, NP * 3, p * 3));
  for (const auto& c : up.crack_tips)
    v.push_back(r.crack_points.empty() ? NAN : c.tip(r.crack_points.back()));
  v.push_back(-r.unaccounted_energy);
  return v;
}

// |reaction| of every boundary condition per history sample (S x B)
std::vector<double> reaction_magnitudes(const SpecimenResult& r, std::size_t B) {
  std::vector<double> out(r.times.size() * B);
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = norm3(&r.reactions[k * 3]);
  return out;
}

std::string job_file(long r) {
  if (r < 0) return "naive.h5";
  std::ostringstream o;
  o << "realizations/r" << std::setw(5) << std::setfill('0') << r << ".h5";
  return o.str();
}

std::string job_signature(const std::string& physics, long r, std::size_t n) {
  // the naive run's means depend on N only through per-realization HDF5 fields; keyed by it
  return physics + (r < 0 ? " naive " + std::to_string(n) : " r" + std::to_string(r));
}

struct Finished {
  std::vector<double> values, times, reactions; // reactions: S x B magnitudes
  double seconds = 0.;
};

bool load(const std::string& path, const std::string& signature, std::size_t n_measures,
          Finished& out) {
  if (!fs::exists(path)) return false;
  try {
    const auto f = h5::File::open_read(path);
    if (f.string_attribute("/", "signature") != signature) return false;
    out.values = f.read_doubles("/measures");
    out.times = f.read_doubles("/history_time");
    out.reactions = f.read_doubles("/reaction_magnitude");
    out.seconds = f.double_attribute("/", "seconds");
    return out.values.size() == n_measures;
  } catch (const std::exception&) {
    return false; // unreadable: run it again
  }
}

void write_job(const std::string& path, const std::string& signature, long r,
               const std::vector<Measure>& names, const std::vector<double>& values,
               const SpecimenResult& res, std::size_t B, const std::string& parameters,
               std::uint64_t seed) {
  auto f = h5::File::create(path);
  std::string list;
  for (const auto& m : names) list += (list.empty() ? "" : ",") + m.name;
  f.write("/measures", values,
          {"mixed (measure_units)", "the run's measures, in the order of measure_names"});
  f.attribute("/measures", "measure_names", list);
  std::string units;
  for (const auto& m : names) units += (units.empty() ? "" : ",") + m.units;
  f.attribute("/measures", "measure_units", units);
  f.write("/history_time", res.times, {"s", "times of the history samples"});
  const auto mag = reaction_magnitudes(res, B);
  f.write("/reaction_magnitude", {res.times.size(), B}, mag.data(),
          {"N", "|reaction| of each boundary condition, axes (history sample, condition)"});
  f.attribute("/", "signature", signature);
  f.attribute("/", "realization", std::int64_t(r)); // -1: the naive run
  f.attribute("/", "seed", std::int64_t(seed));
  f.attribute("/", "seconds", res.seconds);
  f.attribute("/", "state_hash", std::to_string(res.state_hash));
  f.attribute("/", "parameters", parameters);
  f.attribute("/", "git_revision", std::string(git_revision()));
  f.commit();
}

// (naive - mean) / stderr; NaN where the ensemble does not vary (every realization the same)
double in_se(double naive, const randomfields::EnsembleSummary& s) {
  return s.stderr > 0. ? (naive - s.mean) / s.stderr : NAN;
}

std::string fmt(double x) {
  std::ostringstream o;
  o << std::setprecision(6) << x;
  return o.str();
}

} // namespace

void run_problem_ensemble(const App& app, const Setup& su, const MpiSession& mpi,
                          const std::string& signature) {
  const EnsembleSetup& E = su.ensemble;
  const UserProblem& up = su.user;
  const std::size_t N = E.realizations, B = up.boundaries.size();
  const bool root = mpi.rank() == 0;
  const auto names = measures_of(up);
  // the physics key: the single run's signature less its git revision (a rebuild alone keeps
  // the finished realizations; the revision is recorded in each file)
  const std::string physics =
      std::string(ensemble_format) + " " + signature.substr(0, signature.find('-'));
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
  for (long r : jobs) {
    Finished f;
    if (!load(app.output(job_file(r)).string(), job_signature(physics, r, N), names.size(), f))
      todo.push_back(r);
  }
  if (root)
    std::cerr << "[impact] ensemble of " << N << " realization(s)" << (E.naive ? " + naive" : "")
              << ": " << jobs.size() << " run(s) in this job, " << jobs.size() - todo.size()
              << " already done; " << mpi.ranks() << " rank(s)" << std::endl;
  std::vector<std::unique_ptr<HeterogeneitySampler>> samplers;
  std::size_t finished_here = 0;
  for (std::size_t k = 0; k < todo.size(); ++k) {
    if (int(k % std::size_t(mpi.ranks())) != mpi.rank()) continue;
    const long r = todo[k];
    SpecimenJob job;
    job.realization = r;
    job.single_run = false;
    job.samplers = &samplers;
    const SpecimenRun run = run_user_problem(app, su, mpi, signature, job);
    write_job(app.output(job_file(r)).string(), job_signature(physics, r, N), r, names,
              values_of(up, run.result), run.result, B, app.resolved_parameters(), up.seed);
    std::cerr << "[impact] "
              << (r < 0 ? std::string("naive run") : "realization " + std::to_string(r))
              << " done in " << fmt(run.result.seconds) << " s (rank " << mpi.rank() << ")"
              << std::endl;
    if (E.kill_after && ++finished_here == E.kill_after) kill(getpid(), SIGKILL);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  if (!root || E.stage == "run") return;

  // 2. the gather (rank 0): every finished realization of the plan, whichever job ran it
  std::vector<Finished> found;
  std::vector<long> found_r;
  std::vector<std::string> missing;
  for (std::size_t r = 0; r < N; ++r) {
    Finished f;
    if (load(app.output(job_file(long(r))).string(), job_signature(physics, long(r), N),
             names.size(), f)) {
      found.push_back(std::move(f));
      found_r.push_back(long(r));
    } else {
      missing.push_back(job_file(long(r)));
    }
  }
  Finished naive;
  const bool have_naive = E.naive && load(app.output("naive.h5").string(),
                                          job_signature(physics, -1, N), names.size(), naive);
  if (E.naive && !have_naive) missing.push_back("naive.h5");

  const std::size_t M = names.size(), n = found.size();
  {
    std::vector<std::string> cols{"realization"};
    for (const auto& m : names) cols.push_back(m.name);
    CsvTable t("one row per finished realization (seeded by (problem/seed, realization) only); "
               "the last row, realization -1, is the naive run when there is one",
               std::move(cols), 10);
    for (std::size_t k = 0; k < n; ++k) {
      t.cell(found_r[k]);
      for (double x : found[k].values) t.cell(x);
      t.end_row();
    }
    if (have_naive) {
      t.cell(-1);
      for (double x : naive.values) t.cell(x);
      t.end_row();
    }
    h5::write_text_atomic(app.output("ensemble.csv").string(), t.text());
  }
  std::vector<randomfields::EnsembleSummary> stats(M);
  for (std::size_t j = 0; j < M; ++j) {
    std::vector<double> x;
    for (const auto& f : found)
      if (std::isfinite(f.values[j])) x.push_back(f.values[j]);
    stats[j] = randomfields::summarize(x);
  }
  {
    CsvTable t("Strategy 1 (the ensemble, eq. (30)) beside Strategy 2 (the naive run, eqs. "
               "(31)-(32)): mean, SD, standard error and the half-width of the 95 % confidence "
               "interval of the mean (Student t, n - 1 degrees of freedom) over the realizations "
               "where the measure is finite; naive_minus_mean_in_se = (naive - mean) / stderr",
               {"measure", "units", "n", "mean", "sd", "stderr", "ci95_half_width", "naive",
                "naive_minus_mean_in_se"},
               10);
    for (std::size_t j = 0; j < M; ++j) {
      const double nv = have_naive ? naive.values[j] : NAN;
      t.row(names[j].name, names[j].units, stats[j].n, stats[j].mean, stats[j].sd, stats[j].stderr,
            stats[j].ci95, nv, in_se(nv, stats[j]));
    }
    h5::write_text_atomic(app.output("ensemble_summary.csv").string(), t.text());
  }
  // the mean load-time curve (|reaction| of each condition) with its 95 % band, beside the
  // naive run's; every run samples the same times (one end time, one sample count)
  if (B > 0 && n > 0) {
    std::vector<std::string> cols{"time_s"};
    for (const auto& c : up.boundaries)
      for (const char* q : {"_mean_N", "_ci95_N", "_naive_N"}) cols.push_back(c.name + q);
    CsvTable t("|reaction| of each boundary condition: the ensemble's mean and the half-width of "
               "its 95 % confidence interval (Student t) per sample, and the naive run's",
               std::move(cols), 10);
    const std::size_t S = found[0].times.size();
    for (std::size_t s = 0; s < S; ++s) {
      t.cell(found[0].times[s]);
      for (std::size_t c = 0; c < B; ++c) {
        std::vector<double> x;
        for (const auto& f : found) x.push_back(f.reactions[s * B + c]);
        const auto st = randomfields::summarize(x);
        t.cell(st.mean).cell(st.ci95).cell(
            have_naive && naive.reactions.size() == S * B ? naive.reactions[s * B + c] : NAN);
      }
      t.end_row();
    }
    h5::write_text_atomic(app.output("ensemble_load_time.csv").string(), t.text());
  }
  double seconds = 0.;
  for (const auto& f : found) seconds += f.seconds;
  std::vector<std::string> measures, missing_json;
  for (std::size_t j = 0; j < M; ++j)
    measures.push_back(json_object({{"name", json_string(names[j].name)},
                                    {"units", json_string(names[j].units)},
                                    {"n", json_number(double(stats[j].n))},
                                    {"mean", json_number(stats[j].mean)},
                                    {"sd", json_number(stats[j].sd)},
                                    {"ci95_half_width", json_number(stats[j].ci95)},
                                    {"naive", json_number(have_naive ? naive.values[j] : NAN)}}));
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
    const double nv = have_naive ? naive.values[j] : NAN;
    md << "| " << names[j].name << " | " << names[j].units << " | " << stats[j].n << " | "
       << fmt(stats[j].mean) << " | ± " << fmt(stats[j].ci95) << " | " << fmt(stats[j].sd) << " | "
       << fmt(nv) << " | " << fmt(in_se(nv, stats[j])) << " |\n";
  }
  md << "\nA naive value more than about 2 standard errors from the ensemble mean says that the "
        "averaged properties do not give the averaged response for that measure (the paper's "
        "question, Sec. 5.2).\n\n";
  if (!missing.empty()) {
    md << "Missing (not finished yet, or by another job's range): ";
    for (std::size_t k = 0; k < missing.size(); ++k) md << (k ? ", " : "") << missing[k];
    md << "\n\n";
  }
  md << "- " << fmt(n ? seconds / double(n) : NAN) << " s per realization\n\n"
     << "Files: ensemble.csv (every realization's measures), ensemble_summary.csv (mean, SD, CI, "
        "naive), ensemble_load_time.csv (mean |reaction| of each condition with its 95 % band "
        "and the naive run's), realizations/ and naive.h5 (each run's measures and reaction "
        "history).\n";
  h5::write_text_atomic(app.output("report.md").string(), md.str());
}

} // namespace periscale::workflows::impact

// Strategies 1 and 2 on a problem of the user's own (problem_ensemble.h): its runs, their files
// and the gather of a folder into the ensemble tables.
#include "periscale/workflows/problem_ensemble.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/csv.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace periscale::workflows {

using namespace periscale::peridynamics;
namespace fs = std::filesystem;

SpecimenProblem specimen_problem(const ProblemRunSetup& s) {
  SpecimenProblem p;
  p.bodies = s.problem.bodies;
  p.boundaries = s.problem.boundaries;
  p.loads = s.problem.loads;
  p.cracks = s.problem.cracks;
  p.points = s.problem.points;
  p.planes = s.problem.planes;
  p.history_samples = s.problem.history_samples;
  p.options = s.options;
  p.end_time = s.end_time;
  p.field_times = s.field_times;
  p.max_energy_growth = s.max_energy_growth;
  p.energy_interval = s.energy_interval;
  return p;
}

void prepare_bodies(System& sys, const ProblemRunSetup& s, long realization,
                    BodySamplers& samplers) {
  const UserProblem& up = s.problem;
  for (std::size_t b = 0; b < up.label_materials.size(); ++b)
    if (!up.label_materials[b].empty())
      apply_label_materials(sys, b, *up.bodies[b].shape, up.label_materials[b],
                            "body: " + up.bodies[b].name + "/label_materials");
  samplers.resize(up.heterogeneity.size());
  for (std::size_t b = 0; b < up.heterogeneity.size(); ++b) {
    const Heterogeneity& h = up.heterogeneity[b];
    if (h.node_perturbation <= 0. && h.fields.empty() && !h.joint.enabled) continue;
    if (realization < 0) { // Strategy 2: every random property at its mean (the joint stays)
      HeterogeneitySampler(h.naive_average(std::max<std::size_t>(1, s.realizations)),
                           sys.bodies()[b], sys.options().spacing)
          .apply(sys, b, up.seed, 0);
      continue;
    }
    if (!samplers[b])
      samplers[b] =
          std::make_unique<HeterogeneitySampler>(h, sys.bodies()[b], sys.options().spacing);
    samplers[b]->apply(sys, b, up.seed, std::uint64_t(realization));
  }
}

SpecimenResult run_problem_realization(const ProblemRunSetup& s, long realization,
                                       BodySamplers& samplers, MPI_Comm domain) {
  ImpactControl ctl;
  ctl.domain = domain;
  try {
    return run_specimen(
        specimen_problem(s), [&](System& sys) { prepare_bodies(sys, s, realization, samplers); },
        {}, ctl);
  } catch (const InvalidParameter& e) { // named by the library: the section's entry
    throw e.renamed(problem_entry(s.problem, e.parameter()));
  }
}

std::vector<EnsembleMeasure> ensemble_measures(const UserProblem& up) {
  std::vector<EnsembleMeasure> m;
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

namespace {

// Bump when a run file's layout or meaning changes: files of another format are rerun.
constexpr const char* ensemble_format = "e1";

double norm3(const double* v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

// |reaction| of every boundary condition per history sample (S x B)
std::vector<double> reaction_magnitudes(const SpecimenResult& r, std::size_t B) {
  std::vector<double> out(r.times.size() * B);
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = norm3(&r.reactions[k * 3]);
  return out;
}

struct Finished {
  std::vector<double> values, times, reactions; // reactions: S x B magnitudes
  double seconds = 0.;
};

bool load(const fs::path& path, const std::string& signature, std::size_t n_measures,
          Finished& out) {
  if (!fs::exists(path)) return false;
  try {
    const auto f = h5::File::open_read(path.string());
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

} // namespace

std::vector<double> ensemble_values(const UserProblem& up, const SpecimenResult& r) {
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

double peak_magnitude(const std::vector<double>& data, std::size_t samples, std::size_t stride,
                      std::size_t offset) {
  double peak = 0.;
  for (std::size_t s = 0; s < samples; ++s)
    peak = std::max(peak, norm3(&data[s * stride + offset]));
  return peak;
}

std::string EnsembleFolder::file(long r) const {
  if (r < 0) return "naive.h5";
  std::ostringstream o;
  o << "realizations/r" << std::setw(5) << std::setfill('0') << r << ".h5";
  return o.str();
}

std::string EnsembleFolder::signature(long r) const {
  // the naive run's means depend on N only through per-realization HDF5 fields; keyed by it
  return std::string(ensemble_format) + " " + physics +
         (r < 0 ? " naive " + std::to_string(realizations) : " r" + std::to_string(r));
}

bool EnsembleFolder::done(const UserProblem& up, long r) const {
  Finished f;
  return load(dir / file(r), signature(r), ensemble_measures(up).size(), f);
}

void EnsembleFolder::write(const UserProblem& up, long r, const SpecimenResult& res,
                           const std::string& parameters, std::uint64_t seed) const {
  const auto names = ensemble_measures(up);
  const std::size_t B = up.boundaries.size();
  fs::create_directories((dir / file(r)).parent_path());
  auto f = h5::File::create((dir / file(r)).string());
  std::string list, units;
  for (const auto& m : names) list += (list.empty() ? "" : ",") + m.name;
  for (const auto& m : names) units += (units.empty() ? "" : ",") + m.units;
  f.write("/measures", ensemble_values(up, res),
          {"mixed (measure_units)", "the run's measures, in the order of measure_names"});
  f.attribute("/measures", "measure_names", list);
  f.attribute("/measures", "measure_units", units);
  f.write("/history_time", res.times, {"s", "times of the history samples"});
  const auto mag = reaction_magnitudes(res, B);
  f.write("/reaction_magnitude", {res.times.size(), B}, mag.data(),
          {"N", "|reaction| of each boundary condition, axes (history sample, condition)"});
  f.attribute("/", "signature", signature(r));
  f.attribute("/", "realization", std::int64_t(r)); // -1: the naive run
  f.attribute("/", "seed", std::int64_t(seed));
  f.attribute("/", "seconds", res.seconds);
  f.attribute("/", "state_hash", std::to_string(res.state_hash));
  f.attribute("/", "parameters", parameters);
  f.attribute("/", "git_revision", std::string(git_revision()));
  f.commit();
}

std::string ensemble_report_notes(const std::vector<std::string>& missing) {
  std::ostringstream md;
  md << "A naive value more than about 2 standard errors from the ensemble mean says that the "
        "averaged properties do not give the averaged response for that measure (the paper's "
        "question, Sec. 5.2).\n\n";
  if (!missing.empty()) {
    md << "Missing (not finished yet, or by another job's range): ";
    for (std::size_t k = 0; k < missing.size(); ++k) md << (k ? ", " : "") << missing[k];
    md << "\n\n";
  }
  return md.str();
}

double naive_minus_mean_in_se(double naive, const randomfields::EnsembleSummary& s) {
  return s.stderr > 0. ? (naive - s.mean) / s.stderr : NAN;
}

EnsembleGather gather_ensemble(const EnsembleFolder& folder, const UserProblem& up,
                               bool deterministic_naive) {
  EnsembleGather g;
  g.measures = ensemble_measures(up);
  const std::size_t N = folder.realizations, B = up.boundaries.size(), M = g.measures.size();
  std::vector<Finished> found;
  std::vector<long> found_r;
  for (std::size_t r = 0; r < N; ++r) {
    Finished f;
    if (load(folder.dir / folder.file(long(r)), folder.signature(long(r)), M, f)) {
      found.push_back(std::move(f));
      found_r.push_back(long(r));
    } else {
      g.missing.push_back(folder.file(long(r)));
    }
  }
  Finished naive;
  if (folder.naive) {
    g.have_naive = load(folder.dir / "naive.h5", folder.signature(-1), M, naive);
    if (!g.have_naive) g.missing.push_back("naive.h5");
  } else if (deterministic_naive && !found.empty()) {
    naive = found[0]; // every realization is the same run: Strategy 1 = Strategy 2
    g.have_naive = true;
  }
  g.found = found.size();
  g.naive.assign(M, NAN);
  if (g.have_naive) g.naive = naive.values;
  for (const auto& f : found) g.seconds += f.seconds;
  {
    std::vector<std::string> cols{"realization"};
    for (const auto& m : g.measures) cols.push_back(m.name);
    CsvTable t("one row per finished realization (seeded by (seed, realization) only); the last "
               "row, realization -1, is the naive run when there is one",
               std::move(cols), 10);
    for (std::size_t k = 0; k < found.size(); ++k) {
      t.cell(found_r[k]);
      for (double x : found[k].values) t.cell(x);
      t.end_row();
    }
    if (g.have_naive && folder.naive) {
      t.cell(-1);
      for (double x : naive.values) t.cell(x);
      t.end_row();
    }
    h5::write_text_atomic((folder.dir / "ensemble.csv").string(), t.text());
  }
  g.stats.resize(M);
  for (std::size_t j = 0; j < M; ++j) {
    std::vector<double> x;
    for (const auto& f : found)
      if (std::isfinite(f.values[j])) x.push_back(f.values[j]);
    g.stats[j] = randomfields::summarize(x);
    if (g.stats[j].n < 2) // one run has no spread to report (not a spread of 0)
      g.stats[j].sd = g.stats[j].stderr = g.stats[j].ci95 = NAN;
  }
  {
    CsvTable t("Strategy 1 (the ensemble, eq. (30)) beside Strategy 2 (the naive run, eqs. "
               "(31)-(32)): mean, SD, standard error and the half-width of the 95 % confidence "
               "interval of the mean (Student t, n - 1 degrees of freedom) over the realizations "
               "where the measure is finite; naive_minus_mean_in_se = (naive - mean) / stderr",
               {"measure", "units", "n", "mean", "sd", "stderr", "ci95_half_width", "naive",
                "naive_minus_mean_in_se"},
               10);
    for (std::size_t j = 0; j < M; ++j)
      t.row(g.measures[j].name, g.measures[j].units, g.stats[j].n, g.stats[j].mean, g.stats[j].sd,
            g.stats[j].stderr, g.stats[j].ci95, g.naive[j],
            naive_minus_mean_in_se(g.naive[j], g.stats[j]));
    h5::write_text_atomic((folder.dir / "ensemble_summary.csv").string(), t.text());
  }
  // the mean load-time curve (|reaction| of each condition) with its 95 % band, beside the
  // naive run's; every run samples the same times (one end time, one sample count)
  if (B > 0 && !found.empty()) {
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
            g.have_naive && naive.reactions.size() == S * B ? naive.reactions[s * B + c] : NAN);
      }
      t.end_row();
    }
    h5::write_text_atomic((folder.dir / "ensemble_load_time.csv").string(), t.text());
  }
  return g;
}

} // namespace periscale::workflows

#include "periscale/workflows/study.h"

#include "periscale/core/hash.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/core/xdmf.h"
#include "periscale/randomfields/statistics.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/csv.h"
#include "periscale/workflows/mpi_session.h"
#include "periscale/workflows/random_field_parameters.h"

#include "case_statistics.h"
#include "ensemble_outputs.h"
#include "realization_file.h"
#include "study_run.h"

#include <mpi.h>

#include <chrono>
#include <omp.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <tuple>

namespace periscale::workflows {

using namespace periscale::peridynamics;
namespace P = dealii::Patterns;
using detail::add_case_row;
using detail::case_columns;
using detail::case_json;
using detail::case_statistics;
using detail::CaseColumns;
using detail::CaseStats;
using detail::declare_study;
using detail::done;
using detail::field_differences;
using detail::FieldDifferences;
using detail::Job;
using detail::job_file;
using detail::load;
using detail::Loaded;
using detail::Options;
using detail::probe_columns;
using detail::property_units;
using detail::speed_key;
using detail::StudyRun;
using detail::wilson;
using detail::write_case_group;
using detail::write_result;
namespace fs = std::filesystem;
using dealii::ParameterHandler;
using randomfields::EnsembleSummary;
using randomfields::summarize;

namespace {

// FNV-1a of a file's bytes ("missing" when absent: its run will fail with a clear error).
std::string file_content_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "missing";
  Fnv1a h;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    h.add(buf, std::size_t(in.gcount()));
  }
  return std::to_string(h.value());
}

} // namespace

bool detail::done(const std::string& path, const std::string& signature) {
  if (!fs::exists(path)) return false;
  try {
    return h5::File::open_read(path).string_attribute("/", "signature") == signature;
  } catch (const std::exception&) {
    return false; // unreadable: run it again
  }
}

std::string detail::speed_key(double v) {
  std::ostringstream o;
  o << "v" << v;
  return o.str();
}

std::string detail::job_file(const StudyCase& c, double v, long r) {
  std::ostringstream o;
  if (r < 0)
    o << "naive/" << c.name << "_" << speed_key(v) << ".h5";
  else
    o << "realizations/" << c.name << "_" << speed_key(v) << "_r" << std::setw(5)
      << std::setfill('0') << r << ".h5";
  return o.str();
}

std::string default_reference_file() {
  return (data_dir() / "reference-values.csv").string();
}

double paper_value(const std::string& file, const StudyCase& c, double speed,
                   const std::vector<int>& tables) {
  if (c.paper_case.empty()) return NAN;
  std::ifstream in(file);
  std::string line;
  std::vector<std::string> head;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, ',')) cols.push_back(x);
    while (cols.size() < 8) cols.emplace_back();
    if (head.empty()) {
      head = cols;
      continue;
    }
    const int table = std::atoi(cols[0].c_str());
    if (std::find(tables.begin(), tables.end(), table) == tables.end()) continue;
    if (cols[1] != c.paper_case || cols[2] != c.paper_m_K || cols[3] != c.paper_m_s0) continue;
    if (!c.paper_density_sd.empty() && cols[5] != c.paper_density_sd) continue;
    if (std::atof(cols[6].c_str()) != speed) continue;
    return cols[7].empty() ? NAN : std::atof(cols[7].c_str());
  }
  return NAN;
}

namespace {

std::vector<EnsembleSummary> column_summaries(const std::vector<const std::vector<double>*>& v) {
  std::vector<std::vector<double>> s;
  for (auto* p : v) s.push_back(*p);
  return randomfields::summarize_elementwise(s);
}

} // namespace

namespace detail {

StudyContext context(const StudyRun& S) {
  return {S.app.output_dir().string(), S.rank, S.ranks, &S.app.prm, &S.base, S.opt.plots};
}

// Stage 1, plan (every rank): the study's options and cases, every case's sampler checked on
// the column lattice, every problem validated, then the jobs (cases x speeds x realizations,
// and the naive runs) with their physics keys, and this job's share of them.
void StudyRun::plan() {
  user_problem = has_user_problem(app.prm);
  base = parse_impact_problem(app.prm, false, !user_problem);
  opt = parse_study(app.prm);
  if (user_problem)
    plan_user_problem(); // the cases' body is one of the problem file's (study_problem.cc)
  else if (!opt.body.empty() || !opt.loading.empty())
    throw InvalidParameter(opt.body.empty() ? "study/loading" : "study/body",
                           opt.body.empty() ? opt.loading : opt.body,
                           "empty for the paper's problem",
                           "they name a body and a loading of a problem file (problem/bodies)");
  // the workflow's own parameters (the pipeline's window stage), then its cases
  if (def.prepare) def.prepare(context(*this));
  std::vector<StudyCase> all = def.cases(app.prm, base);
  for (auto& c : all)
    if (opt.selected.size() == 1 && opt.selected[0] == "all")
      cases.push_back(c);
    else if (std::find(opt.selected.begin(), opt.selected.end(), c.name) != opt.selected.end())
      cases.push_back(c);
  for (const auto& s : opt.selected) {
    if (s == "all") continue;
    if (std::none_of(all.begin(), all.end(), [&](const StudyCase& c) { return c.name == s; })) {
      std::string names;
      for (const auto& c : all) names += (names.empty() ? "" : "|") + c.name;
      throw InvalidParameter("study/cases", s, names + " or all");
    }
  }
  if (cases.empty()) throw InvalidParameter("study/cases", "(none)", "at least one case");

  // groups of ranks, each sharing its runs (domain decomposition)
  {
    const int R = opt.ranks_per_realization;
    if (ranks % R != 0)
      throw InvalidParameter("study/ranks_per_realization", std::to_string(R),
                             "a divisor of this job's " + std::to_string(ranks) + " MPI rank(s)");
    group = rank / R, group_rank = rank % R, groups = ranks / R;
    if (R > 1) MPI_Comm_split(MPI_COMM_WORLD, group, rank, &group_comm);
  }
  // threads: an explicit solver/threads wins; otherwise share the node's cores among ranks
  MPI_Comm node;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank, MPI_INFO_NULL, &node);
  int node_ranks = 1;
  MPI_Comm_size(node, &node_ranks);
  MPI_Comm_free(&node);
  if (base.threads > 0)
    omp_set_num_threads(base.threads);
  else if (node_ranks > 1)
    omp_set_num_threads(std::max(1, omp_get_num_procs() / node_ranks));

  // every (speed, end time) problem is checked now, before any folder or file is made
  for (std::size_t v = 0; v < opt.speeds.size(); ++v) {
    if (user_problem) {
      try {
        specimen_problem(problem_setup(nullptr, v)).validate();
      } catch (const InvalidParameter& e) {
        throw e.renamed(problem_entry(user, e.parameter()));
      }
      continue;
    }
    ImpactProblem p = base.problem;
    set_impact_speed(p, opt.speeds[v]);
    p.end_time = opt.end_times[v];
    p.validate();
  }
  // the workflow's own computation (the pipeline's windows: the fields its cases read)
  if (def.prepare_fields) def.prepare_fields(context(*this));
  // validate every case's heterogeneity on the column lattice and set up its sampler once
  {
    System probe(base.problem.bodies, base.problem.options);
    const auto& col = probe.bodies()[base.problem.target_body];
    for (const auto& c : cases) {
      samplers.push_back(std::make_unique<HeterogeneitySampler>(c.heterogeneity, col,
                                                                base.problem.options.spacing));
      naive_samplers.push_back(std::make_unique<HeterogeneitySampler>(
          c.heterogeneity.naive_average(opt.realizations), col, base.problem.options.spacing));
      if (c.safety_factor)
        require_in_range("StudyCase.safety_factor", *c.safety_factor, 0., 1., true);
    }
  }
  const std::string range_tag = opt.range_set ? "_run_" + std::to_string(opt.range_begin) + "_" +
                                                    std::to_string(opt.range_end)
                                              : std::string();
  if (rank == 0)
    h5::write_text_atomic(
        app.output(opt.gathers() ? "parameters.prm" : "parameters" + range_tag + ".prm").string(),
        app.resolved_parameters());
  if (!user_problem) {
    fs::create_directories(app.output("realizations"));
    fs::create_directories(app.output("naive"));
  }

  // ---- 2. jobs --------------------------------------------------------------------------
  std::string base_sig = strip_subsections(app.resolved_parameters(), {"output", "debug", "study"});
  {
    std::string t;
    std::istringstream in(base_sig);
    for (std::string line; std::getline(in, line);)
      if (line.find("set threads") == std::string::npos) t += line + "\n";
    base_sig = t;
  }
  problem_for = [this](const StudyCase& c, std::size_t v) {
    ImpactProblem p = base.problem;
    set_impact_speed(p, opt.speeds[v]);
    p.end_time = opt.end_times[v];
    p.field_times.clear();
    for (double f : opt.field_fractions) p.field_times.push_back(f * p.end_time);
    if (c.safety_factor) p.options.safety_factor = *c.safety_factor;
    if (c.heterogeneity.joint.enabled) { // where the centre line crosses the joint plane
      const auto& joint = c.heterogeneity.joint;
      p.joint_x = p.bodies.at(p.target_body).corner[0] +
                  joint.centre_fraction[0] * p.bodies.at(p.target_body).size[0];
      // the broken slab's extent along the tracers' line, which lies up to h/2 off the
      // column's centre in y and z (nodes sit at cell centres)
      const auto n = joint.normal();
      p.joint_half_width_x =
          (0.5 * joint.thickness + 0.5 * p.options.spacing * (std::abs(n[1]) + std::abs(n[2]))) /
          std::abs(n[0]);
    }
    return p;
  };
  if (user_problem) plan_problem_jobs(base_sig);
  n_of.resize(cases.size(), 0);
  for (std::size_t v = 0; v < opt.speeds.size() && !user_problem; ++v)
    for (std::size_t c = 0; c < cases.size(); ++c) {
      if (!cases[c].runs_at(opt.speeds[v])) continue;
      const bool random = cases[c].heterogeneity.random();
      const std::size_t n = random || opt.all_as_ensembles ? opt.realizations : 1;
      n_of[c] = n;
      const bool naive = opt.naive && (random || opt.all_as_ensembles);
      for (long r = naive ? -1 : 0; r < long(n); ++r) {
        Job j{c, v, r, app.output(job_file(cases[c], opt.speeds[v], r)).string(), ""};
        std::ostringstream s;
        s << std::setprecision(17) << base_sig << "\ncase " << cases[c].name << " "
          << cases[c].heterogeneity.describe() << "\nspeed " << opt.speeds[v] << " end "
          << opt.end_times[v] << " safety " << cases[c].safety_factor.value_or(0.)
          << " fields"; // (0: the solver's)
        for (double f : opt.field_fractions) s << " " << f;
        s << "\nseed " << opt.seed << " realization " << r;
        // a field read from a file enters by its content, not its path (the path depends on
        // how the output folder is spelled; the content is what the physics sees)
        for (const auto& f : cases[c].heterogeneity.fields)
          if (!f.hdf5_file.empty())
            s << "\nfield file " << file_content_hash(f.file_of(std::uint64_t(std::max(0L, r))));
        // keyed by the physics inputs and the file format, not the git revision: a rebuild
        // keeps the finished realizations (the revision is recorded in each file)
        j.signature = std::to_string(fnv(s.str())) + "-" + result_format;
        jobs.push_back(j);
      }
    }
  // this job's runs (its realization range; none when only gathering), dealt round robin
  for (std::size_t k = 0; k < jobs.size(); ++k)
    if (opt.runs() && opt.in_range(jobs[k].r)) mine.push_back(k);
  // one pass over the realization files: runs left overall and on this rank (for the ETA)
  for (std::size_t q = 0; q < mine.size(); ++q)
    if (!done(jobs[mine[q]].file, jobs[mine[q]].signature)) {
      ++todo;
      todo_here += int(q % std::size_t(groups)) == group;
    }
  if (rank == 0)
    std::cerr << "[" << def.name << "] " << cases.size() << " case(s) x " << opt.speeds.size()
              << " speed(s): " << jobs.size() << " runs"
              << (opt.range_set
                      ? ", " + std::to_string(mine.size()) + " in realization range " +
                            std::to_string(opt.range_begin) + ":" + std::to_string(opt.range_end)
                      : std::string())
              << ", " << (opt.runs() ? mine.size() - todo : 0) << " already done"
              << (opt.runs() ? "" : " (gather only)") << "; " << ranks << " rank(s) x "
              << omp_get_max_threads() << " thread(s)"
              << (groups < ranks ? ", " + std::to_string(ranks / groups) + " ranks per run"
                                 : std::string())
              << std::endl;

  params = app.resolved_parameters();
}

// Stage 2, run (every rank): this job's runs round robin over the groups of ranks (one rank
// each unless study/ranks_per_realization > 1), each written to its realization file by the
// group's first rank (a finished file is skipped: resume).
void StudyRun::run() {
  std::size_t finished_here = 0;
  const auto run_start = std::chrono::steady_clock::now();
  std::vector<BodySamplers> problem_samplers(cases.size()); // a problem file's, per case
  for (std::size_t q = 0; q < mine.size(); ++q) {
    if (int(q % std::size_t(groups)) != group) continue;
    const Job& j = jobs[mine[q]];
    // the group's first rank decides, so that a group never splits over a file appearing
    int finished = group_rank == 0 ? int(done(j.file, j.signature)) : 0;
    if (group_comm != MPI_COMM_NULL) MPI_Bcast(&finished, 1, MPI_INT, 0, group_comm);
    if (finished) continue;
    const StudyCase& c = cases[j.c];
    if (user_problem) { // a problem file's specimen (study_problem.cc)
      const SpecimenResult res = run_problem_job(j, problem_samplers[j.c]);
      ++finished_here;
      if (opt.kill_after && finished_here == opt.kill_after && group_rank != 0)
        kill(getpid(), SIGKILL);
      if (group_rank != 0) continue;
      folders.at({j.c, j.v}).write(user, j.r, res, params, opt.seed);
      std::cerr << "[" << def.name << "] rank " << rank << ": " << c.name << ", " << opt.loading
                << " at " << opt.speeds[j.v] << " m/s, "
                << (j.r < 0 ? std::string("naive") : "r" + std::to_string(j.r)) << ": "
                << fmt(res.seconds, 3) << " s" << std::endl;
      if (opt.kill_after && finished_here == opt.kill_after) kill(getpid(), SIGKILL);
      continue;
    }
    const HeterogeneitySampler& smp = j.r < 0 ? *naive_samplers[j.c] : *samplers[j.c];
    AppliedHeterogeneity applied;
    MidplaneLayout mid;
    std::vector<std::pair<std::string, std::vector<double>>> mid_fields;
    const ImpactProblem p = problem_for(c, j.v);
    ImpactControl control;
    control.domain = group_comm; // every rank of the group runs it; bit-identical to one rank
    const auto res = run_impact(
        p,
        [&](System& s) {
          applied = smp.apply(s, p.target_body, opt.seed, std::uint64_t(std::max(0L, j.r)));
          mid = midplane_layout(s, p.target_body);
          for (const auto& f : smp.heterogeneity().fields) {
            const auto& arr = property_values(s, f.property);
            std::vector<double> v;
            for (auto i : mid.node) v.push_back(arr[i]);
            mid_fields.emplace_back(to_string(f.property), v);
          }
        },
        {}, control);
    ++finished_here;
    if (opt.kill_after && finished_here == opt.kill_after && group_rank != 0)
      kill(getpid(), SIGKILL);
    if (group_rank != 0) continue;
    fs::create_directories(fs::path(j.file).parent_path());
    write_result(j.file, j.signature, res, mid, applied, mid_fields, j.r, params, opt.seed);
    std::cerr << "[" << def.name << "] rank " << rank << ": " << c.name << " at " << opt.speeds[j.v]
              << " m/s, "
              << (j.r < 0 ? std::string("naive") : std::string("r").append(std::to_string(j.r)))
              << ": wave speed " << fmt(res.fit.speed) << " m/s, spall "
              << (res.spall.spalled ? "yes" : "no") << ", " << fmt(res.seconds, 3) << " s";
    {
      // progress in batch logs: runs left on this rank at this rank's mean time per run
      const double el =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
      std::cerr << " (" << finished_here << "/" << todo_here << " on this rank, ETA "
                << fmt(el / double(finished_here) *
                           double(todo_here - std::min(todo_here, finished_here)),
                       3)
                << " s)";
    }
    std::cerr << std::endl;
    if (opt.kill_after && finished_here == opt.kill_after) kill(getpid(), SIGKILL);
  }
  if (group_comm != MPI_COMM_NULL) MPI_Comm_free(&group_comm);
}

// Stage 3, gather (rank 0): from whatever realization files of the plan exist, the statistics
// per case and speed, ensemble.h5 (+ XDMF), the CSV tables and summary.json; missing runs and
// the revisions of the gathered ones are noted for the report.
void StudyRun::gather() {
  if (user_problem) return gather_problem();
  std::map<std::string, std::string> signature_of;
  for (const auto& j : jobs) signature_of[j.file] = j.signature;

  // ---- 4. gather (rank 0): statistics, ensemble.h5, tables -------------------------------
  auto ens = h5::File::create(app.output("ensemble.h5").string());
  ens.attribute("/", "parameters", params);
  ens.attribute("/", "git_revision", std::string(git_revision()));
  ens.attribute("/", "study", def.name);
  ens.attribute("/", "seed", std::int64_t(opt.seed));
  ens.attribute("/", "spacing_m", base.problem.options.spacing);
  std::ostringstream json_cases;
  std::vector<std::pair<std::string, std::vector<xdmf::Grid>>> midplane_xdmf;
  CsvTable table("",
                 {"case",
                  "label",
                  "impact_speed_m_s",
                  "realizations",
                  "wave_speed_mean_m_s",
                  "wave_speed_sd_m_s",
                  "wave_speed_ci95_m_s",
                  "naive_wave_speed_m_s",
                  "difference_m_s",
                  "difference_ci95_m_s",
                  "paper_wave_speed_m_s",
                  "spall_fraction",
                  "spall_fraction_ci95_low",
                  "spall_fraction_ci95_high",
                  "naive_spall",
                  "spall_mass_mean_kg",
                  "spall_velocity_mean_m_s",
                  "column_damage_mean",
                  "column_damage_sd",
                  "seconds_per_realization",
                  "wave_speed_n",
                  "spall_damage_plane_fraction",
                  "spall_damage_plane_ci95_low",
                  "spall_damage_plane_ci95_high",
                  "rear_ejection_fraction",
                  "rear_ejection_ci95_low",
                  "rear_ejection_ci95_high",
                  "rear_ejection_mass_fraction_mean",
                  "wave_speed_before_joint_m_s",
                  "wave_speed_across_joint_m_s",
                  "bulk_front_speed_mean_m_s",
                  "bulk_front_speed_sd_m_s",
                  "bulk_front_speed_ci95_m_s",
                  "bulk_front_speed_n",
                  "naive_bulk_front_speed_m_s",
                  "bulk_front_difference_m_s",
                  "bulk_front_difference_ci95_m_s",
                  "naive_spall_damage_plane",
                  "naive_rear_ejection"},
                 8);
  CsvTable conv("", {"case", "impact_speed_m_s", "n", "running_mean_m_s", "running_ci95_m_s"}, 8);
  CsvTable hist("",
                {"case", "impact_speed_m_s", "time_s", "probe", "mean_vx_m_s", "sd_vx_m_s",
                 "ci95_vx_m_s", "naive_vx_m_s"},
                7);
  std::vector<std::string> json_items;
  std::map<std::pair<std::size_t, std::size_t>, Loaded> first;
  const char* probes[4] = {"quarter", "half", "three_quarter", "rear"};
  for (std::size_t v = 0; v < opt.speeds.size(); ++v)
    for (std::size_t c = 0; c < cases.size(); ++c) {
      const StudyCase& sc = cases[c];
      if (!sc.runs_at(opt.speeds[v])) continue;
      const std::string g = "/" + sc.name + "/" + speed_key(opt.speeds[v]);
      std::vector<Loaded> rs;
      std::vector<double> indices; // realization index of each entry of rs
      for (long r = 0; r < long(n_of[c]); ++r) {
        const std::string file = app.output(job_file(sc, opt.speeds[v], r)).string();
        if (!done(file, signature_of[file])) {
          missing.push_back(job_file(sc, opt.speeds[v], r));
          continue;
        }
        rs.push_back(load(file));
        revisions.insert(rs.back().revision);
        indices.push_back(double(r));
      }
      if (rs.empty()) continue; // nothing to gather for this case and speed
      // statistics (pure: case_statistics.cc), then the outputs
      const CaseColumns col = case_columns(rs);
      Loaded naive;
      bool has_naive = false;
      const std::string nf = app.output(job_file(sc, opt.speeds[v], -1)).string();
      const bool wants_naive = opt.naive && (sc.heterogeneity.random() || opt.all_as_ensembles);
      if (wants_naive && done(nf, signature_of[nf])) {
        naive = load(nf);
        revisions.insert(naive.revision);
        has_naive = true;
      } else if (wants_naive) {
        missing.push_back(job_file(sc, opt.speeds[v], -1));
      } else if (!sc.heterogeneity.random() && !rs.empty()) {
        naive = rs[0]; // deterministic: Strategy 1 = Strategy 2
        has_naive = true;
      }
      const CaseStats st =
          case_statistics(rs, col, has_naive ? &naive : nullptr,
                          paper_value(opt.reference_file, sc, opt.speeds[v], def.paper_tables));
      add_case_row(table, sc, opt.speeds[v], st, col);
      // convergence of the ensemble mean wave speed with N
      for (std::size_t n = 1; n <= col.wave.size(); ++n) {
        const auto s = summarize(std::span<const double>(col.wave.data(), n));
        conv.row(sc.name, opt.speeds[v], n, s.mean, (n > 1 ? s.ci95 : NAN));
      }
      // tracer histories: element-wise statistics
      std::vector<const std::vector<double>*> hv;
      for (const auto& l : rs) hv.push_back(&l.history_vx);
      const auto hs = column_summaries(hv);
      const auto& ht = rs[0].history_time;
      for (std::size_t n = 0; n < ht.size(); ++n)
        for (int q = 0; q < 4; ++q) {
          const auto& s = hs[n * 4 + q];
          hist.row(sc.name, opt.speeds[v], ht[n], probes[q], s.mean, s.sd, (s.n > 1 ? s.ci95 : NAN),
                   (st.has_naive && naive.history_vx.size() == hs.size()
                        ? naive.history_vx[n * 4 + q]
                        : NAN));
        }
      if (auto grids = write_case_group(ens, g, sc, rs, indices, col, st, naive, hs))
        midplane_xdmf.push_back(
            {"ensemble_midplane_" + sc.name + "_" + speed_key(opt.speeds[v]) + ".xdmf",
             std::move(*grids)});
      json_items.push_back(case_json(sc, opt.speeds[v], st, col, rs));
      stats[{c, v}] = st;
      first[{c, v}] = std::move(rs[0]);
    }
  ens.commit();
  for (const auto& [file, grids] : midplane_xdmf)
    xdmf::write(app.output(file).string(), "midplane", grids, xdmf::Collection::temporal);
  h5::write_text_atomic(app.output("table.csv").string(), table.text());
  h5::write_text_atomic(app.output("wave_speed_convergence.csv").string(), conv.text());
  h5::write_text_atomic(app.output("tracer_velocity_ensemble.csv").string(), hist.text());

  // field differences between cases (time-step study): every node's final speed
  // (a study that compares none: the header only)
  const FieldDifferences fd = field_differences(
      def.compare_cases_fields ? cases : std::vector<StudyCase>{}, opt.speeds, first);
  if (def.compare_cases_fields)
    h5::write_text_atomic(app.output("field_differences.csv").string(), fd.csv);

  const std::string summary =
      json_object({{"workflow", json_string(def.name)},
                   {"git_revision", json_string(git_revision())},
                   {"spacing_m", json_number(base.problem.options.spacing)},
                   {"seed", std::to_string(opt.seed)},
                   {"ranks", std::to_string(ranks)},
                   {"ranks_per_realization", std::to_string(opt.ranks_per_realization)},
                   {"threads_per_rank", std::to_string(omp_get_max_threads())},
                   {"cases", json_array(json_items)},
                   {"missing_runs", json_array([&] {
                      std::vector<std::string> m;
                      for (const auto& x : missing) m.push_back(json_string(x));
                      return m;
                    }())},
                   {"revisions_of_runs", json_array([&] {
                      std::vector<std::string> m;
                      for (const auto& x : revisions) m.push_back(json_string(x));
                      return m;
                    }())},
                   {"field_differences", json_array(fd.json_items)}});
  h5::write_text_atomic(app.output("summary.json").string(), summary + "\n");

  field_differences_csv = fd.csv;
  if (opt.plots) figures = run_plot_script("plot_study.py", {app.output_dir().string()});
}

// The bulk-front speed beside the first-motion one: the line through the times at which each
// cross-section's mean x-velocity passes the threshold (SectionArrivals). At 4000 m/s the first
// motion of single centre-line nodes is set by nodes bouncing ahead of the shock through
// contacts and varies chaotically between realizations (docs/peridynamics.md, "Wave speed at
// 4000 m/s"); a section's momentum averages over the cross-section.
} // namespace detail

int run_study(int argc, char** argv, const StudyDefinition& def) {
  MpiSession mpi(argc, argv, MpiSession::Threads::multiple);
  const int rank = mpi.rank(), ranks = mpi.ranks();
  App app(def.name, def.description);
  // keyed by their inputs, reused by design
  app.shared_subfolders = {"realizations", "naive", "effective", "cases"};
  app.declare_named = declare_problem_sections; // a problem file: body: NAME ...
  app.named_sections_help = problem_sections_help();
  // a job running one realization range shares the folder with the other ranges' jobs: it
  // takes a lock of its own (two jobs of one range still exclude each other)
  app.lock_name = [](ParameterHandler& prm) {
    prm.enter_subsection("study");
    std::string range = dealii::Utilities::trim(prm.get("realization_range"));
    const std::string stage = prm.get("stage");
    prm.leave_subsection();
    if (stage != "run" || range.empty()) return std::string(".periscale.lock");
    for (char& ch : range)
      if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    return ".periscale.run_" + range + ".lock";
  };
  int rc = 0;
  bool computing = false;
  StudyRun S(app, def, rank, ranks);
  try {
    // ---- 1. parameters (every rank; nothing runs on invalid input) --------------------------
    const bool go = app.parse(argc, argv, [&](ParameterHandler& prm) {
      declare_impact_problem(prm, {.spacing = 1e-3}, false);
      declare_problem_lists(prm);
      declare_study(prm, def);
      if (def.declare) def.declare(prm);
    });
    if (!go) {
      return 0;
    }
    S.plan();
    computing = true;
    S.run();
    mpi.barrier();
    S.effective(); // Strategy 3 (effective_model/enabled): every rank, after every run
    computing = false;
    if (rank != 0) {
      return 0;
    }
    if (!S.opt.gathers()) {
      std::size_t present = 0;
      for (const auto& j : S.jobs) present += done(j.file, j.signature);
      std::cerr << "[" << def.name << "] stage run: " << present << " of " << S.jobs.size()
                << " runs of the study are done; build the ensemble with --set study/stage=gather"
                << std::endl;
      return 0;
    }
    S.gather();
    S.report();
    app.record_run_files();
  } catch (const std::exception& e) {
    if (rank == 0 || computing)
      // one write: under mpirun the ranks' lines do not interleave
      std::cerr << app.name() + ": error: " + app.explain(e) + "\n" << std::flush;
    if (computing && ranks > 1) mpi.abort(1);
    rc = 1;
  }
  return rc;
}

} // namespace periscale::workflows

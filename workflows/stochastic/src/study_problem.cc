// A study on a problem file (problem/bodies): every case of the workflow applied to one body of
// the user's specimen (study/body), at every speed of study/speeds given to the loading the
// user names (study/loading: a body's initial speed or a velocity boundary condition's), each
// (case, speed) an ensemble of the specimen's responses (Strategy 1, eq. (30)) beside its naive
// run (Strategy 2, eqs. (31)-(32)) in cases/<case>_v<speed>/, and a case x measure table.
#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/workflows/csv.h"

#include "study_run.h"

#include <omp.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace periscale::workflows::detail {

using namespace periscale::peridynamics;
namespace fs = std::filesystem;

namespace {

std::string names_of(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "(none)" : out;
}

double norm3(const std::array<double, 3>& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

// FNV-1a of a file's bytes ("missing": its run fails with a clear error)
std::string content_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "missing";
  std::ostringstream s;
  s << in.rdbuf();
  return std::to_string(fnv(s.str()));
}

std::string fmt6(double x) {
  std::ostringstream o;
  o << std::setprecision(6) << x;
  return o.str();
}

} // namespace

void StudyRun::plan_user_problem() {
  const fs::path input = app.input_file();
  user = parse_user_problem(app.prm,
                            input.empty() ? fs::current_path() : fs::absolute(input).parent_path());
  std::vector<std::string> bodies, velocities;
  for (const auto& b : user.bodies) bodies.push_back(b.name);
  for (const auto& c : user.boundaries)
    if (c.kind == PrescribedKind::velocity && norm3(c.value) > 0.) velocities.push_back(c.name);
  // the body the cases set
  if (opt.body.empty()) {
    if (user.bodies.size() != 1)
      throw InvalidParameter("study/body", "(empty)",
                             "one of the problem's bodies: " + names_of(bodies),
                             "the body whose heterogeneity each case sets; the problem has " +
                                 std::to_string(user.bodies.size()));
    body = 0;
  } else {
    const auto it = std::find(bodies.begin(), bodies.end(), opt.body);
    if (it == bodies.end())
      throw InvalidParameter("study/body", opt.body,
                             "one of the problem's bodies: " + names_of(bodies));
    body = std::size_t(it - bodies.begin());
  }
  const Heterogeneity& own = user.heterogeneity[body];
  if (own.random() || own.joint.enabled)
    throw InvalidParameter("study/body", user.bodies[body].name,
                           "a body without heterogeneity of its own (no node_perturbation or "
                           "random_property in its body: section): each case sets it");
  // what the speeds set
  const std::string allowed = "a body (" + names_of(bodies) +
                              ") or a velocity boundary condition with a non-zero velocity (" +
                              names_of(velocities) + ") of the problem, whose speed the " +
                              "entries of study/speeds set";
  const auto loads = dealii::Utilities::split_string_list(opt.loading, ',');
  if (loads.empty() || opt.loading.empty())
    throw InvalidParameter("study/loading", "(empty)", allowed);
  require_distinct("study/loading", loads);
  for (const auto& name : loads) {
    const std::size_t before = loading_bodies.size() + loading_boundaries.size();
    for (std::size_t b = 0; b < user.bodies.size(); ++b)
      if (user.bodies[b].name == name) loading_bodies.push_back(b);
    for (std::size_t c = 0; c < user.boundaries.size(); ++c)
      if (user.boundaries[c].name == name) {
        if (std::find(velocities.begin(), velocities.end(), name) == velocities.end())
          throw InvalidParameter("study/loading", opt.loading, allowed,
                                 "boundary " + name +
                                     " is not a velocity condition with a non-zero velocity");
        loading_boundaries.push_back(c);
      }
    if (loading_bodies.size() + loading_boundaries.size() == before)
      throw InvalidParameter("study/loading", opt.loading, allowed, name + " is neither");
  }
  if (app.origin("problem/seed") != "default")
    throw InvalidParameter("problem/seed", app.value_of("problem/seed"), "its default",
                           "a study's realization r is drawn from (study/seed, r): set that");
  if (opt.effective.enabled)
    throw InvalidParameter("effective_model/enabled", "true", "false on a problem file",
                           "Strategy 3 calibrates the paper's column observables (wave speeds, "
                           "damage along the column)");
  // the cases see the body as the paper's cases see the column: its material and its box
  base.problem.bodies = user.bodies;
  base.problem.target_body = body;
}

ProblemRunSetup StudyRun::problem_setup(const StudyCase* c, std::size_t v) const {
  ProblemRunSetup s;
  s.problem = user;
  s.problem.seed = opt.seed;
  if (c) s.problem.heterogeneity[body] = c->heterogeneity;
  s.options = base.problem.options;
  if (c && c->safety_factor) s.options.safety_factor = *c->safety_factor;
  s.end_time = opt.end_times[v];
  for (double f : opt.field_fractions) s.field_times.push_back(f * s.end_time);
  s.max_energy_growth = base.problem.max_energy_growth;
  s.realizations = opt.realizations;
  const double speed = opt.speeds[v];
  for (std::size_t b : loading_bodies) {
    auto& u = s.problem.bodies[b].velocity;
    const double n = norm3(u);
    const std::array<double, 3> dir = n > 0. ? std::array<double, 3>{u[0] / n, u[1] / n, u[2] / n}
                                             : std::array<double, 3>{1., 0., 0.};
    for (int a = 0; a < 3; ++a) u[a] = speed * dir[a];
  }
  for (std::size_t c : loading_boundaries) {
    auto& u = s.problem.boundaries[c].value;
    const double n = norm3(u);
    for (int a = 0; a < 3; ++a) u[a] *= speed / n;
  }
  return s;
}

void StudyRun::plan_problem_jobs(const std::string& base_sig) {
  n_of.assign(cases.size(), 0);
  for (std::size_t v = 0; v < opt.speeds.size(); ++v)
    for (std::size_t c = 0; c < cases.size(); ++c) {
      if (!cases[c].runs_at(opt.speeds[v])) continue;
      const ProblemRunSetup s = problem_setup(&cases[c], v);
      bool random = false;
      for (const auto& h : s.problem.heterogeneity) random = random || h.random();
      const std::size_t n = random || opt.all_as_ensembles ? opt.realizations : 1;
      n_of[c] = n;
      const bool naive = opt.naive && (random || opt.all_as_ensembles);
      std::ostringstream sig;
      sig << std::setprecision(17) << base_sig << "\ncase " << cases[c].name << " "
          << cases[c].heterogeneity.describe() << "\nbody " << user.bodies[body].name << " loading "
          << opt.loading << " speed " << opt.speeds[v] << " end " << opt.end_times[v] << " safety "
          << cases[c].safety_factor.value_or(0.) << " fields";
      for (double f : opt.field_fractions) sig << " " << f;
      sig << "\nseed " << opt.seed << " realizations " << n;
      // a field read from a file enters by its content, not its path
      for (const auto& f : cases[c].heterogeneity.fields)
        if (!f.hdf5_file.empty())
          for (std::size_t r = 0; r < (f.per_realization_file() ? n : 1); ++r)
            sig << "\nfield file " << content_hash(f.file_of(r));
      EnsembleFolder folder{app.output("cases/" + cases[c].name + "_" + speed_key(opt.speeds[v])),
                            std::to_string(fnv(sig.str())), n, naive};
      for (long r = naive ? -1 : 0; r < long(n); ++r)
        jobs.push_back({c, v, r, (folder.dir / folder.file(r)).string(), folder.signature(r)});
      folders[{c, v}] = folder;
      problem_random[{c, v}] = random;
    }
}

SpecimenResult StudyRun::run_problem_job(const Job& j, BodySamplers& samplers) {
  return run_problem_realization(problem_setup(&cases[j.c], j.v), j.r, samplers, group_comm);
}

void StudyRun::gather_problem() {
  CsvTable table("one row per case, speed of study/loading and measure: Strategy 1 (the ensemble "
                 "of the specimen's responses, eq. (30)) beside Strategy 2 (the naive run, eqs. "
                 "(31)-(32)); mean, SD, standard error and the half-width of the 95 % confidence "
                 "interval of the mean (Student t) over the realizations where the measure is "
                 "finite; naive_minus_mean_in_se = (naive - mean) / stderr. Deterministic cases "
                 "run once: their naive value is that run.",
                 {"case", "label", "impact_speed_m_s", "measure", "units", "n", "mean", "sd",
                  "stderr", "ci95_half_width", "naive", "naive_minus_mean_in_se",
                  "seconds_per_realization"},
                 10);
  std::vector<std::string> items;
  for (std::size_t v = 0; v < opt.speeds.size(); ++v)
    for (std::size_t c = 0; c < cases.size(); ++c) {
      if (!cases[c].runs_at(opt.speeds[v])) continue;
      const EnsembleFolder& f = folders.at({c, v});
      EnsembleGather g = gather_ensemble(f, user, !problem_random.at({c, v}));
      const std::string rel = "cases/" + f.dir.filename().string() + "/";
      for (const auto& m : g.missing) missing.push_back(rel + m);
      std::vector<std::string> measures;
      for (std::size_t k = 0; k < g.measures.size(); ++k) {
        const auto& s = g.stats[k];
        const double se = naive_minus_mean_in_se(g.naive[k], s);
        table.row(cases[c].name, "\"" + cases[c].label + "\"", opt.speeds[v], g.measures[k].name,
                  g.measures[k].units, s.n, s.mean, s.sd, s.stderr, s.ci95, g.naive[k], se,
                  g.seconds_per_realization());
        measures.push_back(json_object({{"name", json_string(g.measures[k].name)},
                                        {"n", json_number(double(s.n))},
                                        {"mean", json_number(s.mean)},
                                        {"ci95_half_width", json_number(s.ci95)},
                                        {"naive", json_number(g.naive[k])}}));
      }
      items.push_back(json_object({{"case", json_string(cases[c].name)},
                                   {"impact_speed_m_s", json_number(opt.speeds[v])},
                                   {"realizations", json_number(double(g.found))},
                                   {"folder", json_string(rel)},
                                   {"measures", json_array(measures)}}));
      problem_stats[{c, v}] = std::move(g);
    }
  h5::write_text_atomic(app.output("table.csv").string(), table.text());
  std::vector<std::string> m;
  for (const auto& x : missing) m.push_back(json_string(x));
  h5::write_text_atomic(app.output("summary.json").string(),
                        json_object({{"workflow", json_string(def.name)},
                                     {"problem", json_string("user-defined (problem/ section)")},
                                     {"body", json_string(user.bodies[body].name)},
                                     {"loading", json_string(opt.loading)},
                                     {"git_revision", json_string(git_revision())},
                                     {"seed", std::to_string(opt.seed)},
                                     {"ranks", std::to_string(ranks)},
                                     {"threads_per_rank", std::to_string(omp_get_max_threads())},
                                     {"cases", json_array(items)},
                                     {"missing_runs", json_array(m)}}) +
                            "\n");
  if (opt.plots) figures = run_plot_script("plot_problem_study.py", {app.output_dir().string()});
}

void StudyRun::report_problem() const {
  std::ostringstream md;
  md << "# " << def.name << " on a problem of your own\n\n"
     << "The study's cases (" << def.description << ") applied to body **" << user.bodies[body].name
     << "** of the problem posed by the `problem` section of "
     << (app.input_file().empty() ? "the command line" : app.input_file())
     << " (parameters.prm has every value), with study/speeds setting the speed of **"
     << opt.loading << "** ("
     << (loading_boundaries.empty() ? "initial speed"
         : loading_bodies.empty()   ? "velocity boundary condition"
                                    : "initial speeds and velocity boundary conditions")
     << "). For each case and speed: the ensemble of the specimen's responses over realizations "
        "of the case's heterogeneity (realization r seeded by (study/seed = "
     << opt.seed
     << ", r) only: the same numbers on any rank or thread count), Strategy 1 (eq. (30)), beside "
        "the naive run (every random property at its mean, Strategy 2, eqs. (31)-(32)). "
        "Deterministic cases run once. The paper (Demmie & Ostoja-Starzewski 2016) has no values "
        "for this problem; its own problem is the study without problem/bodies.\n\n";
  for (std::size_t v = 0; v < opt.speeds.size(); ++v) {
    md << "## " << opt.loading << " at " << opt.speeds[v] << " m/s, " << opt.end_times[v] * 1e6
       << " us\n\n| case | measure | n | ensemble mean | 95 % CI of the mean | SD | naive run | "
          "(naive - mean) / s.e. |\n|---|---|---|---|---|---|---|---|\n";
    for (std::size_t c = 0; c < cases.size(); ++c) {
      const auto it = problem_stats.find({c, v});
      if (it == problem_stats.end()) continue;
      const EnsembleGather& g = it->second;
      for (std::size_t k = 0; k < g.measures.size(); ++k)
        md << "| " << cases[c].label << " | " << g.measures[k].name << " | " << g.stats[k].n
           << " | " << fmt6(g.stats[k].mean) << " | ± " << fmt6(g.stats[k].ci95) << " | "
           << fmt6(g.stats[k].sd) << " | " << fmt6(g.naive[k]) << " | "
           << fmt6(naive_minus_mean_in_se(g.naive[k], g.stats[k])) << " |\n";
    }
    md << "\n| case | realizations | s per realization |\n|---|---|---|\n";
    for (std::size_t c = 0; c < cases.size(); ++c) {
      const auto it = problem_stats.find({c, v});
      if (it == problem_stats.end()) continue;
      md << "| " << cases[c].label << " | " << it->second.found << " | "
         << fmt6(it->second.seconds_per_realization()) << " |\n";
    }
    md << "\n";
  }
  if (figures) {
    for (double v : opt.speeds)
      md << "![Load-time curves at " << v
         << " m/s: ensemble mean |reaction| of each boundary condition per case with its 95 % "
            "band, the naive run dashed](load_time_v"
         << v << ".png)\n\n";
    md << "![Peak reaction per case: ensemble mean with its 95 % CI against the naive "
          "run](peak_reactions.png)\n\n";
  }
  // the workflow's own stage (the pipeline's windows), without the paper's wave-speed rows
  if (def.extra_report) md << def.extra_report(context(*this), {});
  md << ensemble_report_notes(missing);
  md << "Files: table.csv (every case, speed and measure), summary.json, and per case and speed "
        "cases/<case>_v<speed>/: ensemble.csv (every realization's measures), "
        "ensemble_summary.csv, ensemble_load_time.csv (mean |reaction| of each boundary "
        "condition with its 95 % band and the naive run's), realizations/ and naive.h5.\n";
  h5::write_text_atomic(app.output("report.md").string(), md.str());
}

} // namespace periscale::workflows::detail

// Workflow random_fields (paper Sec. 2, Fig. 3): realizations of Gaussian WSS isotropic fields
// on a lattice, their empirical covariance against the model, and the correlation length.
//
// Recipe:
//   1. read and validate parameters (nothing runs on invalid input);
//   2. per correlation case: compute the circulant embedding once, draw the realizations,
//      apply the marginal transform;
//   3. measure: sample mean and variance, covariance along the axes (and radially),
//      estimated l_c, with ensemble standard errors;
//   4. write HDF5 + XDMF fields, CSV tables, summary.json, report.md, and the figures.
#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/randomfields/circulant_embedding.h"
#include "periscale/randomfields/field_io.h"
#include "periscale/randomfields/statistics.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/random_field_parameters.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <tuple>

using namespace periscale;
using namespace periscale::randomfields;
using namespace periscale::workflows;
namespace P = dealii::Patterns;

namespace {

struct StatisticsParameters {
  double max_lag = 0.; // [m]; 0 = 5 l_c
  bool radial = true;
  static void declare(dealii::ParameterHandler& prm) {
    prm.enter_subsection("statistics");
    prm.declare_entry("max_lag", "0", P::Double(0.),
                      "Largest lag [m] of the empirical covariance; 0 means 5 correlation "
                      "lengths (capped by the lattice).");
    prm.declare_entry("radial", "true", P::Bool(),
                      "Also compute the radially binned covariance of realization 0 (2D/3D).");
    prm.leave_subsection();
  }
  void parse(dealii::ParameterHandler& prm) {
    prm.enter_subsection("statistics");
    max_lag = prm.get_double("max_lag");
    radial = prm.get_bool("radial");
    prm.leave_subsection();
  }
};

struct OutputParameters {
  bool write_fields = true, plots = true;
  static void declare(dealii::ParameterHandler& prm) {
    prm.enter_subsection("output");
    prm.declare_entry("write_fields", "true", P::Bool(),
                      "Write the realizations to HDF5 (+ XDMF for ParaView).");
    prm.declare_entry("plots", "true", P::Bool(), "Make PNG figures (needs python3-matplotlib).");
    prm.leave_subsection();
  }
  void parse(dealii::ParameterHandler& prm) {
    prm.enter_subsection("output");
    write_fields = prm.get_bool("write_fields");
    plots = prm.get_bool("plots");
    prm.leave_subsection();
  }
};

struct CaseResult {
  std::string label;
  CorrelationModel model;
  EmbeddingInfo embedding;
  bool correlated = true;
  double model_lc = 0, model_lc_closed = 0;
  EnsembleSummary mean, variance, lc;
  std::vector<EnsembleSummary> correlation; // normalized, per lag
  std::size_t max_lag_cells = 0;
  double seconds = 0;
};

std::string fmt(double x, int p = 5) {
  std::ostringstream os;
  os << std::setprecision(p) << x;
  return os.str();
}

// The parameters as read and checked (nothing runs on invalid input).
struct Inputs {
  LatticeParameters lp;
  CorrelationParameters cp;
  MarginalParameters mp;
  EmbeddingParameters ep;
  EnsembleParameters ens;
  StatisticsParameters sp;
  OutputParameters op;
  std::string field_units;
};

void declare(dealii::ParameterHandler& prm) {
  LatticeParameters::declare(prm);
  CorrelationParameters::declare(prm);
  MarginalParameters::declare(prm);
  prm.enter_subsection("marginal");
  prm.declare_entry("units", "1", dealii::Patterns::Anything(),
                    "Units of the field values (and of mean, sd, weibull_scale, lower, "
                    "upper), UDUNITS-style (e.g. Pa, kg/m^3); 1: a pure number. Written "
                    "as the units attribute of the field datasets.");
  prm.leave_subsection();
  EmbeddingParameters::declare(prm);
  EnsembleParameters::declare(prm, 2);
  StatisticsParameters::declare(prm);
  OutputParameters::declare(prm);
}

Inputs read_inputs(App& app) {
  Inputs in;
  in.lp.parse(app.prm);
  in.cp.parse(app.prm);
  in.mp.parse(app.prm);
  in.ep.parse(app.prm);
  in.ens.parse(app.prm);
  in.sp.parse(app.prm);
  in.op.parse(app.prm);
  {
    // This workflow reports covariances and correlation lengths: a field of sd 0 is a
    // constant whose correlation is 0/0. (The library allows it: studies use constant fields.)
    app.prm.enter_subsection("marginal");
    const std::string dist = app.prm.get("distribution");
    const double sd = app.prm.get_double("sd");
    app.prm.leave_subsection();
    if ((dist == "gaussian" || dist == "lognormal") && !(sd > 0.))
      throw InvalidParameter("marginal/sd", format_double(sd),
                             "(0, inf) for random_fields (sd = 0 is a constant field: its "
                             "correlation is undefined)");
  }
  app.prm.enter_subsection("marginal");
  in.field_units = app.prm.get("units");
  app.prm.leave_subsection();
  if (in.field_units.empty() || in.field_units.size() > 40 ||
      !std::all_of(in.field_units.begin(), in.field_units.end(),
                   [](unsigned char c) { return std::isgraph(c); }))
    throw InvalidParameter("marginal/units", in.field_units,
                           "1 to 40 printable characters without spaces (e.g. 1, Pa, kg/m^3)");
  return in;
}

// Realizations of one case (the embedding is computed once and reused), marginal applied.
std::vector<std::vector<double>> draw(const Inputs& in, CaseResult& r) {
  const auto& [lat, mp, ep, ens] = std::tie(in.lp.lattice, in.mp, in.ep, in.ens);
  std::vector<std::vector<double>> fields;
  Progress prog("random_fields " + r.label, ens.n_realizations);
  if (mp.correlated) {
    GaussianFieldGenerator gen(r.model, lat, ep.options);
    r.embedding = gen.info();
    std::cerr << "[random_fields " << r.label << "] " << r.embedding.describe() << std::endl;
    fields.resize(ens.n_realizations);
    for (std::size_t k = 0; k < ens.n_realizations; k += 2) {
      const std::uint64_t kk = ens.first_realization + k;
      auto pair = gen.realizations(ens.seed, kk, std::min<std::size_t>(2, ens.n_realizations - k));
      for (std::size_t q = 0; q < pair.size(); ++q) fields[k + q] = std::move(pair[q]);
      prog.update(std::min(k + 2, ens.n_realizations));
    }
  } else {
    for (std::size_t k = 0; k < ens.n_realizations; ++k) {
      fields.push_back(white_noise(lat, ens.seed, ens.first_realization + k));
      prog.update(k + 1);
    }
  }
  for (auto& f : fields) mp.apply(f);
  prog.finish();
  return fields;
}

// The statistics square the values: both must stay finite in double precision.
void require_finite_squares(App& app, const std::vector<std::vector<double>>& fields) {
  double vmax = 0.;
  for (const auto& f : fields)
    for (double x : f) vmax = std::isfinite(x) ? std::max(vmax, std::abs(x)) : INFINITY;
  if (!(vmax < 1e150)) {
    app.prm.enter_subsection("marginal");
    const std::string dist = app.prm.get("distribution");
    const double mean = app.prm.get_double("mean"), sd = app.prm.get_double("sd");
    app.prm.leave_subsection();
    const std::string par = dist == "weibull"     ? "marginal/weibull_scale"
                            : dist == "uniform"   ? "marginal/upper"
                            : std::abs(mean) > sd ? "marginal/mean"
                                                  : "marginal/sd";
    std::ostringstream d;
    d << "the field reaches |value| = " << vmax << "; nothing was written";
    throw InvalidParameter(par, "(see marginal/*)",
                           "a marginal whose values stay below 1e150 in magnitude (the "
                           "covariance squares them)",
                           d.str());
  }
}

// Statistics per realization, then over the ensemble.
void measure(const Inputs& in, const std::vector<std::vector<double>>& fields, CaseResult& r) {
  const auto& lat = in.lp.lattice;
  const double h = lat.spacing[0];
  const double max_lag_m = in.sp.max_lag > 0 ? in.sp.max_lag : 5. * r.model_lc;
  std::size_t max_lag = static_cast<std::size_t>(std::floor(max_lag_m / h));
  for (int a = 0; a < lat.dim; ++a) max_lag = std::min(max_lag, lat.n[a] - 1);
  r.max_lag_cells = max_lag;
  std::vector<double> means, vars, lcs;
  std::vector<std::vector<double>> corr;
  for (const auto& f : fields) {
    const SampleMoments m = sample_moments(f);
    means.push_back(m.mean);
    vars.push_back(m.variance);
    std::vector<double> cov(max_lag + 1, 0.);
    for (int a = 0; a < lat.dim; ++a) {
      auto ca = axis_covariance(f, lat, a, max_lag);
      for (std::size_t k = 0; k <= max_lag; ++k) cov[k] += ca[k] / lat.dim;
    }
    lcs.push_back(estimate_correlation_length(cov, h));
    std::vector<double> rho(max_lag + 1);
    for (std::size_t k = 0; k <= max_lag; ++k) rho[k] = cov[k] / cov[0];
    corr.push_back(rho);
  }
  r.mean = summarize(means);
  r.variance = summarize(vars);
  r.lc = summarize(lcs);
  r.correlation = summarize_elementwise(corr);
  // last guard: no table gets a non-finite number
  for (double x : {r.mean.mean, r.variance.mean})
    if (!std::isfinite(x))
      throw std::runtime_error("non-finite sample statistics for " + r.label +
                               "; nothing was written for it");
  for (const auto& c : r.correlation)
    if (!std::isfinite(c.mean))
      throw std::runtime_error("non-finite empirical correlation for " + r.label +
                               " (constant field?); nothing was written for it");
}

// covariance_<case>.csv, radial_covariance_<case>.csv, fields_<case>.h5 and .xdmf
void write_case_outputs(App& app, const Inputs& in, const std::vector<std::vector<double>>& fields,
                        const CaseResult& r) {
  const auto& [lat, mp, ens, sp, op] = std::tie(in.lp.lattice, in.mp, in.ens, in.sp, in.op);
  const double h = lat.spacing[0];
  const std::size_t max_lag = r.max_lag_cells;
  {
    std::ostringstream csv;
    csv << "# empirical correlation along the lattice axes (averaged over axes and "
           "realizations) vs the model; "
        << r.label << "\nlag_m,model_correlation,empirical_mean,empirical_stderr\n";
    csv << std::setprecision(10);
    for (std::size_t k = 0; k <= max_lag; ++k)
      csv << k * h << "," << (mp.correlated ? r.model(k * h) : (k == 0 ? 1. : 0.)) << ","
          << r.correlation[k].mean << "," << r.correlation[k].stderr << "\n";
    h5::write_text_atomic(app.output("covariance_" + r.label + ".csv").string(), csv.str());
  }
  if (sp.radial && lat.dim >= 2) {
    const auto rc = radial_covariance(fields[0], lat, max_lag * h, h);
    std::ostringstream csv;
    csv << "# radially binned covariance of realization 0 (bins of one spacing); " << r.label
        << "\nr_m,covariance,pairs,model_covariance\n"
        << std::setprecision(10);
    const double var = r.variance.mean;
    for (std::size_t b = 0; b < rc.r.size(); ++b)
      csv << rc.r[b] << "," << rc.covariance[b] << "," << rc.pairs[b] << ","
          << var * (mp.correlated ? r.model(rc.r[b]) : (b == 0 ? 1. : 0.)) << "\n";
    h5::write_text_atomic(app.output("radial_covariance_" + r.label + ".csv").string(), csv.str());
  }
  if (op.write_fields) {
    FieldFileMetadata meta;
    meta.seed = ens.seed;
    meta.field_units = in.field_units;
    meta.text["model"] = mp.correlated ? r.model.describe() : "white_noise";
    meta.text["marginal"] = mp.marginal.describe();
    meta.text["parameters"] = app.resolved_parameters();
    meta.text["git_revision"] = git_revision();
    meta.text["embedding"] = r.embedding.describe();
    meta.numbers["model_correlation_length_m"] = r.model_lc;
    meta.numbers["embedding_tau"] = r.embedding.tau;
    meta.numbers["first_realization"] = static_cast<double>(ens.first_realization);
    meta.numbers["fluctuation_divisor"] = mp.fluctuation_divisor;
    const std::string base = "fields_" + r.label;
    write_fields_h5(app.output(base + ".h5").string(), lat, fields, meta);
    write_fields_xdmf(app.output(base + ".xdmf").string(), base + ".h5", lat, fields.size());
  }
}

std::string summary_json(const Inputs& in, const std::vector<CaseResult>& results) {
  const auto& [lat, mp, ens] = std::tie(in.lp.lattice, in.mp, in.ens);
  const double h = lat.spacing[0];
  std::vector<std::string> cases;
  for (const auto& r : results) {
    cases.push_back(json_object({
        {"label", json_string(r.label)},
        {"model", json_string(r.correlated ? r.model.describe() : "white_noise")},
        {"alpha", json_number(r.model.alpha)},
        {"n_realizations", std::to_string(ens.n_realizations)},
        {"sample_mean", json_number(r.mean.mean)},
        {"sample_mean_stderr", json_number(r.mean.stderr)},
        {"sample_variance", json_number(r.variance.mean)},
        {"sample_variance_stderr", json_number(r.variance.stderr)},
        {"target_mean", json_number(mp.marginal.distribution_mean())},
        {"target_variance",
         json_number(std::pow(mp.marginal.distribution_sd() / mp.fluctuation_divisor, 2))},
        {"estimated_correlation_length_m", json_number(r.lc.mean)},
        {"estimated_correlation_length_stderr_m", json_number(r.lc.stderr)},
        {"model_correlation_length_m", json_number(r.correlated ? r.model_lc : 0.)},
        {"model_correlation_length_closed_form_m", json_number(r.model_lc_closed)},
        {"embedding",
         json_array({std::to_string(r.embedding.m[0]), std::to_string(r.embedding.m[1]),
                     std::to_string(r.embedding.m[2])})},
        {"embedding_exact", r.embedding.exact ? "true" : "false"},
        {"embedding_tau", json_number(r.embedding.tau)},
        {"seconds", json_number(r.seconds)},
    }));
  }
  const std::string lattice_json = json_object(
      {{"dim", std::to_string(lat.dim)},
       {"n",
        json_array({std::to_string(lat.n[0]), std::to_string(lat.n[1]), std::to_string(lat.n[2])})},
       {"spacing_m", json_number(h)}});
  return json_object({{"workflow", json_string("random_fields")},
                      {"git_revision", json_string(git_revision())},
                      {"seed", std::to_string(ens.seed)},
                      {"marginal", json_string(mp.marginal.describe())},
                      {"lattice", lattice_json},
                      {"cases", json_array(cases)}}) +
         "\n";
}

std::string report_md(const Inputs& in, const std::vector<CaseResult>& results, bool figures) {
  const auto& [lat, mp, ens] = std::tie(in.lp.lattice, in.mp, in.ens);
  const double h = lat.spacing[0];
  std::ostringstream md;
  md << "# Random fields (paper Sec. 2, Fig. 3)\n\n"
     << "Lattice " << lat.describe() << ", spacing " << h << " m; marginal "
     << mp.marginal.describe() << (mp.correlated ? "" : " (uncorrelated white noise)") << "; seed "
     << ens.seed << "; " << ens.n_realizations << " realization(s) per case; git " << git_revision()
     << ".\n\n"
     << "The paper shows two realizations of the powered exponential (stable) model, eq. (3), "
        "on a 1000x1000 lattice (Fig. 3) without stating alpha or A; the default here "
        "contrasts alpha = 1 (rough, exponential) with alpha = 2 (smooth, Gaussian) at the "
        "same correlation length.\n\n"
     << "| case | embedding | exact | tau | sample mean (± s.e.) | sample variance (± s.e.) "
        "| estimated l_c [m] (± s.e.) | model l_c [m] (quadrature) | closed form [m] |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : results)
    md << "| " << r.label << " | " << r.embedding.m[0] << "x" << r.embedding.m[1] << "x"
       << r.embedding.m[2] << " | " << (r.embedding.exact ? "yes" : "no") << " | "
       << fmt(r.embedding.tau, 3) << " | " << fmt(r.mean.mean) << " ± " << fmt(r.mean.stderr, 2)
       << " | " << fmt(r.variance.mean) << " ± " << fmt(r.variance.stderr, 2) << " | "
       << fmt(r.lc.mean) << " ± " << fmt(r.lc.stderr, 2) << " | " << fmt(r.model_lc, 8) << " | "
       << fmt(r.model_lc_closed, 8) << " |\n";
  md << "\nThe estimated l_c integrates the empirical correlation along the lattice axes up to "
        "its first zero crossing; on a finite lattice it is biased low (the sample mean is "
        "subtracted), more so for long-tailed models.\n\n";
  if (figures) {
    md << "![Fig. 3 analog: realization 0 of each case](fig3_realizations.png)\n\n"
       << "![Empirical correlation vs model, l_c marked](covariance.png)\n";
  } else {
    md << "(figures not made: see the warning on stderr)\n";
  }
  md << "\nFiles: `fields_<case>.h5` (dataset /realizations, shape (n, nx, ny[, nz]), C "
        "order), `fields_<case>.xdmf` (ParaView), `covariance_<case>.csv`, "
        "`radial_covariance_<case>.csv`, `summary.json`, `parameters.prm`.\n";
  return md.str();
}

} // namespace

int main(int argc, char** argv) {
  App app("random_fields",
          "Gaussian WSS random fields by circulant embedding (paper Sec. 2, Fig. 3)");
  return run_workflow(app, [&]() -> int {
    if (!app.parse(argc, argv, declare)) return 0;
    const Inputs in = read_inputs(app);
    h5::write_text_atomic(app.output("parameters.prm").string(), app.resolved_parameters());
    std::vector<CaseResult> results;
    for (std::size_t c = 0; c < in.cp.cases.size(); ++c) {
      CaseResult r;
      r.label = in.cp.labels[c];
      r.model = in.cp.cases[c];
      r.correlated = in.mp.correlated;
      r.model_lc = r.model.correlation_length();
      r.model_lc_closed = r.model.correlation_length_closed_form();
      const auto t0 = std::chrono::steady_clock::now();
      const auto fields = draw(in, r);
      require_finite_squares(app, fields);
      measure(in, fields, r);
      write_case_outputs(app, in, fields, r);
      r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      results.push_back(std::move(r));
    }
    h5::write_text_atomic(app.output("summary.json").string(), summary_json(in, results));
    // figures (never fail the computation)
    const bool figures = in.op.plots && in.op.write_fields &&
                         run_plot_script("plot_random_fields.py", {app.output_dir().string()});
    h5::write_text_atomic(app.output("report.md").string(), report_md(in, results, figures));
    std::cerr << "[random_fields] wrote " << app.output_dir().string() << "/report.md" << std::endl;
    return 0;
  });
}

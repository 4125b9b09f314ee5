// Strategy 3's part of a study's outputs: effective_model.csv (the fitted model per case),
// three_strategies.csv (naive, ensemble and effective observables per case, speed and set),
// effective_histories.csv (the tracer histories of the three), and the report.md section that
// puts the three strategies and their costs side by side.
#include "periscale/core/hdf5_io.h"
#include "periscale/workflows/csv.h"

#include "study_run.h"

#include <cmath>

namespace periscale::workflows::detail {

using namespace periscale::peridynamics;

namespace {

// root mean square of (a - b) over the history samples (NaN when the lengths differ)
double history_rms(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size() || a.empty()) return NAN;
  double s = 0.;
  for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s / double(a.size()));
}
double rms(const std::vector<double>& a) {
  return history_rms(a, std::vector<double>(a.size(), 0.));
}
// The fitted kernel's long-wave terms against the naive model's (long_wave_expansion): the
// gradient length follows the exponent alone, C11 the stiffness scale too.
struct GradientTerm {
  double length = NAN, length_se = NAN, naive_length = NAN, c11_ratio = NAN;
};

std::string pm(const randomfields::EnsembleSummary& s, int p = 5) {
  if (s.n == 0) return "—";
  return fmt(s.mean, p) + (s.n > 1 ? " ± " + fmt(s.ci95, 2) : std::string());
}

} // namespace

void StudyRun::effective_report(std::ostringstream& md) const {
  if (!opt.effective.enabled) return;
  const auto& so = base.problem.options;
  const Stencil stencil = make_stencil(so.spacing, so.horizon_factor, so.partial_volume);
  const double delta = so.horizon_factor * so.spacing;
  auto gradient_term = [&](const CalibrationResult& f, const std::vector<EffectiveParameter>& p) {
    auto expansion = [&](double alpha) {
      return long_wave_expansion(stencil, so.spacing, delta, alpha, 1.);
    };
    GradientTerm g;
    const double a = f.values.micromodulus_exponent;
    g.length = expansion(a).gradient_length();
    g.naive_length = expansion(0.).gradient_length();
    g.c11_ratio = f.values.stiffness_scale * expansion(a).C11 / expansion(0.).C11;
    for (std::size_t j = 0; j < p.size(); ++j)
      if (p[j] == EffectiveParameter::micromodulus_exponent && std::isfinite(f.standard_error[j])) {
        const double se = f.standard_error[j];
        g.length_se = 0.5 * std::abs(expansion(std::min(a + se, 2.999)).gradient_length() -
                                     expansion(std::max(a - se, -2.999)).gradient_length());
      }
    return g;
  };
  const auto& fitted = opt.effective.calibration.fitted;
  std::vector<std::string> cols{"case", "calibration_speed_m_s", "calibration_realizations"};
  for (auto p : fitted) {
    cols.push_back(to_string(p));
    cols.push_back(to_string(p) + "_se");
  }
  for (const char* c :
       {"chi2", "chi2_start", "observations", "chi2_per_dof", "iterations", "evaluations",
        "calibration_seconds", "seconds_per_realization", "naive_seconds", "status",
        "gradient_length_m", "gradient_length_se_m", "naive_gradient_length_m", "c11_ratio"})
    cols.push_back(c);
  CsvTable fits("", cols, 8);
  CsvTable three("",
                 {"case", "impact_speed_m_s", "set", "realizations", "observable", "ensemble_mean",
                  "ensemble_ci95", "naive", "effective"},
                 8);
  CsvTable hist("",
                {"case", "impact_speed_m_s", "set", "time_s", "probe", "ensemble_mean_vx_m_s",
                 "ensemble_se_vx_m_s", "naive_vx_m_s", "effective_vx_m_s"},
                7);
  const char* probes[4] = {"quarter", "half", "three_quarter", "rear"};
  md << "## Strategy 3: effective nonlocal model\n\n"
     << "One deterministic bond-based model on the naive specimen (mean properties), its "
        "parameters fitted so that its single run reproduces the ensemble mean of the "
     << (opt.effective.calibration.use_histories ? "tracer x-velocity histories, " : "")
     << (opt.effective.calibration.use_wave_speed ? "first-motion speed, " : "")
     << (opt.effective.calibration.use_bulk_front ? "bulk-front speed, " : "")
     << (opt.effective.calibration.use_damage ? "column damage, " : "")
     << "each residual in standard errors of the mean (GSL trust-region least squares; "
        "docs/effective_model.md). Calibrated on the first "
     << opt.effective.calibration_fraction * 100.
     << " % of the realizations at one speed; checked on the rest (independent realizations) "
        "and at the other speeds (their whole ensembles). Parameter ± 1 standard error from "
        "(J^T J)^-1, inflated by chi2/dof where that exceeds 1.\n\n";
  for (const auto& ec : effective_cases) {
    const StudyCase& sc = cases[ec.c];
    const double vcal = opt.speeds[ec.v];
    md << "### " << sc.label << " (calibrated at " << vcal << " m/s)\n\n";
    if (!ec.error.empty()) {
      md << "Not calibrated: " << ec.error << "\n\n";
      continue;
    }
    const auto& f = ec.fit;
    const GradientTerm g = gradient_term(f, fitted);
    {
      fits.cell(sc.name).cell(vcal).cell(ec.checks.empty() ? 0 : ec.checks[0].n);
      for (std::size_t j = 0; j < fitted.size(); ++j)
        fits.cell(f.values.get(fitted[j])).cell(f.standard_error[j]);
      fits.cell(f.chi2).cell(f.chi2_start).cell(f.observations).cell(f.chi2_per_dof());
      fits.cell(f.iterations).cell(f.evaluations).cell(f.seconds);
      fits.cell(ec.seconds_per_realization).cell(ec.naive_seconds).cell("\"" + f.status + "\"");
      fits.cell(g.length).cell(g.length_se).cell(g.naive_length).cell(g.c11_ratio);
      fits.end_row();
    }
    md << "| parameter | fitted ± SE |\n|---|---|\n";
    for (std::size_t j = 0; j < fitted.size(); ++j)
      md << "| " << to_string(fitted[j]) << " | " << fmt(f.values.get(fitted[j]), 5) << " ± "
         << (std::isfinite(f.standard_error[j]) ? fmt(f.standard_error[j], 2)
                                                : std::string("not identifiable"))
         << " |\n";
    md << "\nchi2 " << fmt(f.chi2, 4) << " over " << f.observations
       << " observations (the histories count as one; chi2/dof " << fmt(f.chi2_per_dof(), 3)
       << "; at the start " << fmt(f.chi2_start, 4) << "), " << f.iterations << " iterations, "
       << f.evaluations << " runs, " << fmt(f.seconds, 3) << " s: " << f.status << ".\n\n"
       << "First nonlocal term of the fitted kernel (paper eq. (28); the lattice's long-wave "
          "expansion rho omega^2 = C11 k^2 - D k^4, phase speed^2 ~ 1 - l^2 k^2): strain-gradient "
          "length l = sqrt(D / C11) = **"
       << fmt(g.length * 1e3, 4) << " mm**"
       << (std::isfinite(g.length_se) ? " ± " + fmt(g.length_se * 1e3, 2) + " mm" : std::string())
       << " (the naive model's, constant micromodulus: " << fmt(g.naive_length * 1e3, 4)
       << " mm); C11 / C11 naive = " << fmt(g.c11_ratio, 4) << ".\n\n";
    md << "| speed [m/s] | set (N) | observable | ensemble mean ± 95 % CI | naive (S2) | "
          "effective (S3) |\n|---|---|---|---|---|---|\n";
    for (const auto& k : ec.checks) {
      const double v = opt.speeds[k.v];
      auto row = [&](const char* name, const randomfields::EnsembleSummary& e, double naive,
                     double eff) {
        md << "| " << v << " | " << k.role << " (" << k.n << ") | " << name << " | " << pm(e)
           << " | " << (k.has_naive ? fmt(naive, 5) : std::string("—")) << " | " << fmt(eff, 5)
           << " |\n";
        three.row(sc.name, v, "\"" + k.role + "\"", k.n, name, e.mean, e.ci95,
                  k.has_naive ? naive : NAN, eff);
      };
      row("first-motion speed [m/s]", k.wave, k.naive.wave_speed, k.effective.wave_speed);
      row("bulk-front speed [m/s]", k.front, k.naive.bulk_front_speed,
          k.effective.bulk_front_speed);
      row("column damage [-]", k.damage, k.naive.column_damage, k.effective.column_damage);
      // the histories: RMS distance from the ensemble mean, against the mean's own SE
      const double se = rms(k.ensemble.standard_error.history_vx);
      const double dn =
          k.has_naive ? history_rms(k.naive.history_vx, k.ensemble.mean.history_vx) : NAN;
      const double de = history_rms(k.effective.history_vx, k.ensemble.mean.history_vx);
      md << "| " << v << " | " << k.role << " (" << k.n
         << ") | history RMS distance from the ensemble mean [m/s] | (mean's SE, RMS: "
         << fmt(se, 3) << ") | " << fmt(dn, 3) << " | " << fmt(de, 3) << " |\n";
      three.row(sc.name, v, "\"" + k.role + "\"", k.n, "history_rms_m_s", 0., se, dn, de);
      const auto& m = k.ensemble.mean.history_vx;
      for (std::size_t n = 0; n < k.history_time.size() && 4 * n + 3 < m.size(); ++n)
        for (int q = 0; q < 4; ++q)
          hist.row(
              sc.name, v, "\"" + k.role + "\"", k.history_time[n], probes[q], m[4 * n + q],
              k.ensemble.standard_error.history_vx[4 * n + q],
              k.has_naive && k.naive.history_vx.size() == m.size() ? k.naive.history_vx[4 * n + q]
                                                                   : NAN,
              k.effective.history_vx.size() == m.size() ? k.effective.history_vx[4 * n + q] : NAN);
    }
    // costs: runs and wall time of each strategy for this case at the calibration speed
    const std::size_t N = ec.realizations;
    md << "\nCost at " << vcal << " m/s: Strategy 1 " << N << " runs, "
       << fmt(ec.seconds_per_realization * double(N), 3) << " s ("
       << fmt(ec.seconds_per_realization, 3) << " s each); Strategy 2 one run, "
       << fmt(ec.naive_seconds, 3) << " s; Strategy 3 a calibration of " << f.evaluations
       << " runs, " << fmt(f.seconds, 3) << " s (on the ensemble's first "
       << (ec.checks.empty() ? 0 : ec.checks[0].n) << " realizations), then one run per use ("
       << (ec.checks.empty() ? std::string("—") : fmt(ec.checks[0].effective_seconds, 3))
       << " s).\n\n";
  }
  md << "Files: `effective_model.csv`, `three_strategies.csv`, `effective_histories.csv`.\n\n";
  h5::write_text_atomic(app.output("effective_model.csv").string(), fits.text());
  h5::write_text_atomic(app.output("three_strategies.csv").string(), three.text());
  h5::write_text_atomic(app.output("effective_histories.csv").string(), hist.text());
}

} // namespace periscale::workflows::detail

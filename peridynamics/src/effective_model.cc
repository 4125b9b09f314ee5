#include "periscale/peridynamics/effective_model.h"

#include "periscale/core/errors.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_vector.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>
#include <memory>

namespace periscale::peridynamics {

double EffectiveValues::get(EffectiveParameter p) const {
  switch (p) {
  case EffectiveParameter::stiffness_scale:
    return stiffness_scale;
  case EffectiveParameter::micromodulus_exponent:
    return micromodulus_exponent;
  case EffectiveParameter::critical_stretch_scale:
    return critical_stretch_scale;
  case EffectiveParameter::yield_scale:
    return yield_scale;
  }
  return NAN;
}

void EffectiveValues::set(EffectiveParameter p, double v) {
  switch (p) {
  case EffectiveParameter::stiffness_scale:
    stiffness_scale = v;
    break;
  case EffectiveParameter::micromodulus_exponent:
    micromodulus_exponent = v;
    break;
  case EffectiveParameter::critical_stretch_scale:
    critical_stretch_scale = v;
    break;
  case EffectiveParameter::yield_scale:
    yield_scale = v;
    break;
  }
}

Observables observables(const ImpactResult& r) {
  Observables o;
  o.history_vx = r.history_vx;
  o.wave_speed = r.fit.speed;
  o.bulk_front_speed = r.section_fit.speed;
  o.wave_speed_stderr = r.fit.stderr;
  o.bulk_front_stderr = r.section_fit.stderr;
  o.column_damage = r.column_damage;
  return o;
}

namespace {

// mean and standard error of the finite entries
std::pair<double, double> mean_and_error(const std::vector<double>& v) {
  double s = 0., s2 = 0.;
  std::size_t n = 0;
  for (double x : v)
    if (std::isfinite(x)) s += x, ++n;
  if (n == 0) return {NAN, NAN};
  const double m = s / double(n);
  for (double x : v)
    if (std::isfinite(x)) s2 += (x - m) * (x - m);
  const double sd = n > 1 ? std::sqrt(s2 / double(n - 1)) : 0.;
  return {m, sd / std::sqrt(double(n))};
}

// The internal coordinates of the fit: the log of a scale (positive, relative steps), and
// alpha = a tanh(x / a) for the exponent, which keeps it inside solver/micromodulus_exponent's
// range (-3, 3) with a = 2.9 (x = alpha near 0).
constexpr double exponent_bound = 2.9;
double to_internal(EffectiveParameter p, double v) {
  return p == EffectiveParameter::micromodulus_exponent
             ? exponent_bound * std::atanh(std::clamp(v / exponent_bound, -0.999999, 0.999999))
             : std::log(v);
}
double from_internal(EffectiveParameter p, double x) {
  return p == EffectiveParameter::micromodulus_exponent
             ? exponent_bound * std::tanh(x / exponent_bound)
             : std::exp(x);
}
double derivative(EffectiveParameter p, double x) { // d value / d x
  if (p != EffectiveParameter::micromodulus_exponent) return std::exp(x);
  const double t = std::tanh(x / exponent_bound);
  return 1. - t * t;
}

struct Fit {
  const ImpactProblem& base;
  const PrepareSystem& prepare;
  const CalibrationTarget& target;
  const CalibrationOptions& opt;
  const ImpactControl& control;
  std::size_t n = 0, evaluations = 0;
  std::map<std::vector<double>, ImpactResult> runs; // by internal coordinates (pruned)

  EffectiveValues values(const gsl_vector* x) const {
    EffectiveValues v = opt.start;
    for (std::size_t j = 0; j < opt.fitted.size(); ++j)
      v.set(opt.fitted[j], from_internal(opt.fitted[j], gsl_vector_get(x, j)));
    return v;
  }
  static std::vector<double> key(const gsl_vector* x) {
    std::vector<double> k(x->size);
    for (std::size_t j = 0; j < x->size; ++j) k[j] = gsl_vector_get(x, j);
    return k;
  }
};

int residual_function(const gsl_vector* x, void* data, gsl_vector* f) {
  auto& fit = *static_cast<Fit*>(data);
  std::vector<double> r;
  if (const auto it = fit.runs.find(Fit::key(x)); it != fit.runs.end()) { // (the start)
    r = calibration_residuals(observables(it->second), fit.target, fit.opt);
    for (std::size_t i = 0; i < fit.n; ++i) gsl_vector_set(f, i, r[i]);
    return GSL_SUCCESS;
  }
  ++fit.evaluations;
  try {
    ImpactResult res = run_effective(fit.base, fit.values(x), fit.prepare, fit.control);
    r = calibration_residuals(observables(res), fit.target, fit.opt);
    fit.runs[Fit::key(x)] = std::move(res);
  } catch (const std::exception&) {
    // a run that cannot be made (unstable at these values): a large residual, so the trust
    // region rejects the step and shrinks
    r.assign(fit.n, 1e3);
  }
  if (r.size() != fit.n) r.assign(fit.n, 1e3); // an observable lost (no wave): as above
  for (std::size_t i = 0; i < fit.n; ++i) gsl_vector_set(f, i, r[i]);
  return GSL_SUCCESS;
}

// After each iteration: only the run at the current position is kept.
void prune(const std::size_t, void* data, const gsl_multifit_nlinear_workspace* w) {
  auto& fit = *static_cast<Fit*>(data);
  const auto k = Fit::key(gsl_multifit_nlinear_position(w));
  for (auto it = fit.runs.begin(); it != fit.runs.end();)
    it = it->first == k ? std::next(it) : fit.runs.erase(it);
}

struct GslDeleter {
  void operator()(gsl_multifit_nlinear_workspace* w) const { gsl_multifit_nlinear_free(w); }
  void operator()(gsl_vector* v) const { gsl_vector_free(v); }
  void operator()(gsl_matrix* m) const { gsl_matrix_free(m); }
};

} // namespace

CalibrationTarget ensemble_target(const std::vector<Observables>& rs) {
  CalibrationTarget t;
  t.realizations = rs.size();
  if (rs.empty()) return t;
  const std::size_t H = rs[0].history_vx.size();
  for (const auto& r : rs)
    if (r.history_vx.size() != H)
      throw InvalidParameter("effective_model (target)", std::to_string(r.history_vx.size()),
                             std::to_string(H) + " history samples in every realization");
  t.mean.history_vx.resize(H);
  t.standard_error.history_vx.resize(H);
  std::vector<double> col(rs.size());
  for (std::size_t i = 0; i < H; ++i) {
    for (std::size_t r = 0; r < rs.size(); ++r) col[r] = rs[r].history_vx[i];
    std::tie(t.mean.history_vx[i], t.standard_error.history_vx[i]) = mean_and_error(col);
  }
  auto scalar = [&](double Observables::*m, double& mean, double& se) {
    for (std::size_t r = 0; r < rs.size(); ++r) col[r] = rs[r].*m;
    std::tie(mean, se) = mean_and_error(col);
  };
  scalar(&Observables::wave_speed, t.mean.wave_speed, t.standard_error.wave_speed);
  scalar(&Observables::bulk_front_speed, t.mean.bulk_front_speed,
         t.standard_error.bulk_front_speed);
  scalar(&Observables::column_damage, t.mean.column_damage, t.standard_error.column_damage);
  return t;
}

void CalibrationOptions::validate() const {
  if (fitted.empty())
    throw InvalidParameter("effective_model/fitted_parameters", "(none)",
                           "one or more of " + effective_parameter_names.allowed());
  for (std::size_t a = 0; a < fitted.size(); ++a)
    for (std::size_t b = a + 1; b < fitted.size(); ++b)
      if (fitted[a] == fitted[b])
        throw InvalidParameter("effective_model/fitted_parameters", to_string(fitted[a]),
                               "each parameter once");
  if (!(use_histories || use_wave_speed || use_bulk_front || use_damage))
    throw InvalidParameter("effective_model/targets", "(none)",
                           "one or more of histories, wave_speed, bulk_front_speed, damage");
  for (auto [name, v] : {std::pair{"stiffness_scale", start.stiffness_scale},
                         {"critical_stretch_scale", start.critical_stretch_scale},
                         {"yield_scale", start.yield_scale}})
    require_in_range(std::string("CalibrationOptions.start.") + name, v, 0., 100., true);
  require_in_range("CalibrationOptions.start.micromodulus_exponent", start.micromodulus_exponent,
                   -exponent_bound, exponent_bound, true, true);
  require_in_range("CalibrationOptions.history_floor_fraction", history_floor_fraction, 0., 1.,
                   true);
  require_in_range("CalibrationOptions.speed_floor", speed_floor, 0., 1e4, true);
  require_in_range("CalibrationOptions.damage_floor", damage_floor, 0., 1., true);
  require_in_range("effective_model/max_iterations", double(max_iterations), 1., 1000.);
  require_in_range("CalibrationOptions.finite_difference_step", finite_difference_step, 0., 0.5,
                   true);
}

ImpactProblem effective_problem(const ImpactProblem& base, const EffectiveValues& v) {
  ImpactProblem p = base;
  Material& m = p.bodies.at(p.target_body).material;
  m.bulk_modulus *= v.stiffness_scale;
  m.shear_modulus *= v.stiffness_scale;
  m.critical_stretch *= v.critical_stretch_scale;
  m.yield_strength *= v.yield_scale;
  p.options.micromodulus_exponent = v.micromodulus_exponent;
  return p;
}

PrepareSystem effective_prepare(const ImpactProblem& base, const EffectiveValues& v,
                                const PrepareSystem& naive_prepare) {
  const Material m0 = base.bodies.at(base.target_body).material;
  const std::size_t target = base.target_body;
  return [m0, target, v, naive_prepare](System& s) {
    // The naive heterogeneity sets its fields to absolute (mean) values: start the target from
    // the unscaled material, let it, then scale every node alike. A node the naive fields left
    // alone ends at exactly the scaled material's value (the same product), so a uniform naive
    // body stays on the kernels' uniform path.
    const auto& b = s.bodies().at(target);
    for (std::size_t i = b.first; i < b.first + b.size(); ++i) {
      s.bulk_modulus[i] = m0.bulk_modulus;
      s.shear_modulus[i] = m0.shear_modulus;
      s.critical_stretch[i] = m0.critical_stretch;
      s.yield_strength[i] = m0.yield_strength;
    }
    if (naive_prepare) naive_prepare(s);
    for (std::size_t i = b.first; i < b.first + b.size(); ++i) {
      s.bulk_modulus[i] *= v.stiffness_scale;
      s.shear_modulus[i] *= v.stiffness_scale;
      s.critical_stretch[i] *= v.critical_stretch_scale;
      s.yield_strength[i] *= v.yield_scale;
    }
  };
}

ImpactResult run_effective(const ImpactProblem& base, const EffectiveValues& v,
                           const PrepareSystem& naive_prepare, const ImpactControl& control) {
  return run_impact(effective_problem(base, v), effective_prepare(base, v, naive_prepare), {},
                    control);
}

std::vector<double> calibration_residuals(const Observables& run, const CalibrationTarget& t,
                                          const CalibrationOptions& o) {
  std::vector<double> r;
  // the scale of a residual: the target's standard error (at least the floor) and the run's
  // own measurement error (a fit's, from its residuals and the sampling of arrival times) in
  // quadrature
  auto add = [&](double model, double mean, double se, double floor, double own = 0.) {
    if (!std::isfinite(mean)) return; // not in the target
    if (!std::isfinite(model)) throw std::runtime_error("observable lost");
    const double s = std::max(std::isfinite(se) ? se : 0., floor);
    const double e = std::isfinite(own) ? own : 0.;
    r.push_back((model - mean) / std::sqrt(s * s + e * e));
  };
  if (o.use_histories) {
    if (run.history_vx.size() != t.mean.history_vx.size())
      throw std::runtime_error("history samples differ");
    double peak = 0.;
    for (double v : t.mean.history_vx) peak = std::max(peak, std::abs(v));
    const double floor = std::max(o.history_floor_fraction * peak, 1e-12);
    for (std::size_t i = 0; i < run.history_vx.size(); ++i)
      add(run.history_vx[i], t.mean.history_vx[i], t.standard_error.history_vx[i], floor);
    // The samples of a history are strongly correlated in time (a shifted front moves them
    // all): the group counts as one observation, its chi2 the mean square of its residuals.
    const double w = 1. / std::sqrt(double(std::max<std::size_t>(r.size(), 1)));
    for (double& v : r) v *= w;
  }
  if (o.use_wave_speed)
    add(run.wave_speed, t.mean.wave_speed, t.standard_error.wave_speed, o.speed_floor,
        run.wave_speed_stderr);
  if (o.use_bulk_front)
    add(run.bulk_front_speed, t.mean.bulk_front_speed, t.standard_error.bulk_front_speed,
        o.speed_floor, run.bulk_front_stderr);
  if (o.use_damage)
    add(run.column_damage, t.mean.column_damage, t.standard_error.column_damage, o.damage_floor);
  return r;
}

CalibrationResult calibrate_effective_model(const ImpactProblem& base,
                                            const PrepareSystem& naive_prepare,
                                            const CalibrationTarget& target,
                                            const CalibrationOptions& opt,
                                            const ImpactControl& control) {
  opt.validate();
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t p = opt.fitted.size();
  Fit fit{base, naive_prepare, target, opt, control, 0, 0, {}};
  // the start: its run fixes the residual count (an observable the start loses cannot be fitted)
  CalibrationResult out;
  {
    ImpactResult first = run_effective(base, opt.start, naive_prepare, control);
    const auto r0 = calibration_residuals(observables(first), target, opt);
    fit.n = r0.size();
    std::size_t n_history = 0;
    if (opt.use_histories)
      for (double v : target.mean.history_vx) n_history += std::isfinite(v);
    out.observations = fit.n - n_history + (n_history > 0);
    out.chi2_start = 0.;
    for (double v : r0) out.chi2_start += v * v;
    std::vector<double> k(p);
    for (std::size_t j = 0; j < p; ++j)
      k[j] = to_internal(opt.fitted[j], opt.start.get(opt.fitted[j]));
    fit.runs[k] = std::move(first);
    fit.evaluations = 1;
  }
  if (out.observations < p)
    throw InvalidParameter("effective_model/targets",
                           std::to_string(out.observations) + " observations",
                           "at least as many observations (the histories count as one) as "
                           "fitted parameters (" +
                               std::to_string(p) + ")");
  gsl_multifit_nlinear_fdf fdf;
  fdf.f = residual_function;
  fdf.df = nullptr; // forward differences (h_df below)
  fdf.fvv = nullptr;
  fdf.n = fit.n;
  fdf.p = p;
  fdf.params = &fit;
  gsl_multifit_nlinear_parameters par = gsl_multifit_nlinear_default_parameters();
  par.h_df = opt.finite_difference_step;
  par.trs = gsl_multifit_nlinear_trs_lm;
  struct HandlerOff { // GSL reports through its status codes here, never by abort()
    gsl_error_handler_t* old = gsl_set_error_handler_off();
    ~HandlerOff() { gsl_set_error_handler(old); }
  } handler_off;
  std::unique_ptr<gsl_multifit_nlinear_workspace, GslDeleter> w(
      gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &par, fit.n, p));
  std::unique_ptr<gsl_vector, GslDeleter> x(gsl_vector_alloc(p));
  for (std::size_t j = 0; j < p; ++j)
    gsl_vector_set(x.get(), j, to_internal(opt.fitted[j], opt.start.get(opt.fitted[j])));
  gsl_multifit_nlinear_init(x.get(), &fdf, w.get());
  int info = 0;
  const int status = gsl_multifit_nlinear_driver(opt.max_iterations, opt.x_tolerance,
                                                 opt.g_tolerance, 0., prune, &fit, &info, w.get());
  out.iterations = gsl_multifit_nlinear_niter(w.get());
  out.status = status == GSL_SUCCESS
                   ? (info == 1 ? "converged (small step)" : "converged (small gradient)")
               : status == GSL_EMAXITER ? "stopped at max_iterations"
                                        : std::string("stopped: ") + gsl_strerror(status);
  const gsl_vector* xf = gsl_multifit_nlinear_position(w.get());
  out.values = fit.values(xf);
  const gsl_vector* f = gsl_multifit_nlinear_residual(w.get());
  gsl_blas_ddot(f, f, &out.chi2);
  out.residuals = fit.n;
  // covariance (J^T J)^-1 of the internal coordinates (residuals are in standard errors),
  // inflated by chi2 / dof where that exceeds 1 (the residuals are correlated in time, and the
  // model may not reach the target); a parameter whose column of J is zero is not identifiable
  const gsl_matrix* J = gsl_multifit_nlinear_jac(w.get());
  std::unique_ptr<gsl_matrix, GslDeleter> cov(gsl_matrix_alloc(p, p));
  gsl_multifit_nlinear_covar(J, 1e-12, cov.get());
  const double inflate = std::max(1., out.chi2_per_dof());
  out.standard_error.assign(p, NAN);
  out.correlation.assign(p * p, NAN);
  std::vector<bool> identifiable(p, false);
  for (std::size_t j = 0; j < p; ++j) {
    double col = 0.;
    for (std::size_t i = 0; i < fit.n; ++i) col += std::abs(gsl_matrix_get(J, i, j));
    identifiable[j] = col > 0. && gsl_matrix_get(cov.get(), j, j) > 0.;
    if (identifiable[j])
      out.standard_error[j] = std::sqrt(gsl_matrix_get(cov.get(), j, j) * inflate) *
                              derivative(opt.fitted[j], gsl_vector_get(xf, j));
  }
  for (std::size_t a = 0; a < p; ++a)
    for (std::size_t b = 0; b < p; ++b)
      if (identifiable[a] && identifiable[b])
        out.correlation[a * p + b] =
            gsl_matrix_get(cov.get(), a, b) /
            std::sqrt(gsl_matrix_get(cov.get(), a, a) * gsl_matrix_get(cov.get(), b, b));
  // the run at the fitted values (kept by the pruning; rerun if GSL ended elsewhere)
  const auto it = fit.runs.find(Fit::key(xf));
  if (it != fit.runs.end()) {
    out.best = std::move(it->second);
  } else {
    out.best = run_effective(base, out.values, naive_prepare, control);
    ++fit.evaluations;
  }
  out.evaluations = fit.evaluations;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

} // namespace periscale::peridynamics

#pragma once
// Strategy 3 of the studies: an effective nonlocal model (paper Sec. 4, eqs. (24)-(28)). The
// paper argues that the ensemble-mean response of a random medium obeys nonlocal equations, a
// kernel whose moments give the effective stiffness (eq. (28), the local term) and
// strain-gradient terms (its higher moments). Here that kernel is a deterministic bond-based
// peridynamic model on the mean (naive) specimen with a small parameter set:
//   stiffness_scale          K_eff / <K>: the kernel's second moment, the long-wave modulus
//   micromodulus_exponent    alpha of c(|xi|) ~ (delta / |xi|)^alpha at a fixed bulk modulus
//                            (micromodulus_profile, lattice.h): the kernel's shape, so its
//                            fourth moment, the dispersion of the mean wave
//   critical_stretch_scale   s0_eff / <s0>: the effective critical stretch
//   yield_scale              Y_eff / <Y>: the effective yield strength
// fitted so that one run reproduces the ensemble mean of the observables the studies record
// (tracer velocity histories, first-motion and bulk-front speeds, column damage), each
// residual in units of the ensemble mean's standard error (with a floor; the history samples,
// correlated in time, weighted by 1/sqrt(count) so that they count as one observation), by GSL's
// trust-region nonlinear least squares (gsl_multifit_nlinear, Levenberg-Marquardt, forward
// difference Jacobian). One evaluation is one run_impact. docs/effective_model.md has the
// method.
#include "periscale/peridynamics/impact_run.h"

#include <array>
#include <cmath>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace periscale::peridynamics {

enum class EffectiveParameter {
  stiffness_scale,
  micromodulus_exponent,
  critical_stretch_scale,
  yield_scale
};
inline constexpr NameTable<EffectiveParameter, 4> effective_parameter_names{
    {{{EffectiveParameter::stiffness_scale, "stiffness_scale"},
      {EffectiveParameter::micromodulus_exponent, "micromodulus_exponent"},
      {EffectiveParameter::critical_stretch_scale, "critical_stretch_scale"},
      {EffectiveParameter::yield_scale, "yield_scale"}}}};
inline std::string to_string(EffectiveParameter p) {
  return effective_parameter_names.name(p);
}

// The effective model's values (1, 0, 1, 1: the naive model).
struct EffectiveValues {
  double stiffness_scale = 1., micromodulus_exponent = 0., critical_stretch_scale = 1.,
         yield_scale = 1.;
  double get(EffectiveParameter p) const;
  void set(EffectiveParameter p, double v);
};

// The observables of one run that a calibration compares (what ImpactResult records).
struct Observables {
  std::vector<double> history_vx; // (samples + 1) x 4 probes [m/s] (ImpactResult::history_vx)
  double wave_speed = NAN, bulk_front_speed = NAN; // first-motion and bulk-front fits [m/s]
  // their fits' own standard errors [m/s] (a run's, the residuals' scale; not the target's)
  double wave_speed_stderr = NAN, bulk_front_stderr = NAN;
  double column_damage = 0.; // [-]
};
Observables observables(const ImpactResult& r);

// What to reproduce: the ensemble mean of each observable and the standard error of that mean
// (SD / sqrt(n)). NaN entries (a fit that failed in every realization) are left out.
struct CalibrationTarget {
  Observables mean, standard_error;
  std::size_t realizations = 0;
};
// Means and standard errors over realizations; a wave or front fit that failed in one
// realization (NaN) is left out of that observable's mean.
CalibrationTarget ensemble_target(const std::vector<Observables>& realizations);

struct CalibrationOptions {
  std::vector<EffectiveParameter> fitted{EffectiveParameter::stiffness_scale,
                                         EffectiveParameter::micromodulus_exponent,
                                         EffectiveParameter::critical_stretch_scale};
  EffectiveValues start; // and the values of the parameters not fitted
  bool use_histories = true, use_wave_speed = true, use_bulk_front = true, use_damage = true;
  // Standard-error floors (a deterministic observable has SE 0): histories, this fraction of
  // the largest |mean velocity|; speeds [m/s]; damage [-].
  double history_floor_fraction = 0.01, speed_floor = 1., damage_floor = 1e-3;
  std::size_t max_iterations = 12;
  // forward-difference step of the Jacobian, in the internal coordinates (log of a scale,
  // the exponent itself): 2 % of a scale, wide enough to step over the bond failures that make
  // the observables jump
  double finite_difference_step = 0.02;
  double x_tolerance = 1e-4, g_tolerance = 1e-8; // GSL's step and gradient tests
  // names effective_model/<key> for what the studies declare, CalibrationOptions.<field> else
  void validate() const;
};

struct CalibrationResult {
  EffectiveValues values;              // fitted (and fixed) values
  std::vector<double> standard_error;  // per fitted parameter (NaN: not identifiable)
  std::vector<double> correlation;     // fitted x fitted, row-major
  double chi2 = NAN, chi2_start = NAN; // sum of squared residuals at the end and the start
  // residuals: history samples and scalars; observations: the histories counted as one
  std::size_t residuals = 0, observations = 0, iterations = 0, evaluations = 0;
  double seconds = 0.; // wall time of the whole calibration
  std::string status;  // GSL's reason for stopping
  ImpactResult best;   // the run at the fitted values
  double chi2_per_dof() const {
    const long dof = long(observations) - long(standard_error.size());
    return dof > 0 ? chi2 / double(dof) : NAN;
  }
};

// The effective model's run: `base` (the naive problem: mean properties), its target body's
// material scaled, the micromodulus profile set; prepare(sys) fills the naive heterogeneity
// (mean fields, joints) and the fields it leaves are scaled after it.
using PrepareSystem = std::function<void(System&)>;
ImpactProblem effective_problem(const ImpactProblem& base, const EffectiveValues& v);
PrepareSystem effective_prepare(const ImpactProblem& base, const EffectiveValues& v,
                                const PrepareSystem& naive_prepare);
ImpactResult run_effective(const ImpactProblem& base, const EffectiveValues& v,
                           const PrepareSystem& naive_prepare, const ImpactControl& control = {});

// The residual vector of one run against a target (in standard errors), in the order
// histories, wave speed, bulk front, damage; the same length for every run of one problem.
std::vector<double> calibration_residuals(const Observables& run, const CalibrationTarget& t,
                                          const CalibrationOptions& o);

// Fits the effective model to the target. Every rank of control.domain calls it alike (each
// evaluation is a collective run_impact) and gets the same result.
CalibrationResult calibrate_effective_model(const ImpactProblem& base,
                                            const PrepareSystem& naive_prepare,
                                            const CalibrationTarget& target,
                                            const CalibrationOptions& options,
                                            const ImpactControl& control = {});

} // namespace periscale::peridynamics

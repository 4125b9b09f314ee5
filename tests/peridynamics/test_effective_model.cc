// The effective nonlocal model (Strategy 3, effective_model.h): the calibration recovers a known
// micromodulus profile and stiffness from synthetic data made by the deterministic model itself,
// a homogeneous ensemble calibrates to the homogeneous model, the effective model at its start
// is the naive run bit for bit, and the target statistics and options checks.
#include "periscale/core/errors.h"
#include "periscale/peridynamics/effective_model.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace periscale;
using namespace periscale::peridynamics;

namespace {

// 100 m/s, a 4 mm steel impactor on a 24 x 5 x 5 mm granite column at 1 mm spacing, to 7 us
// (the wave crosses the column once): one run takes a few tens of milliseconds.
ImpactProblem small_column() {
  ImpactProblem p;
  p.bodies = {{"impactor", Material::steel_4340(), {-4e-3, 0, 0}, {4e-3, 5e-3, 5e-3}, {100., 0, 0}},
              {"column", Material::westerly_granite(), {0, 0, 0}, {24e-3, 5e-3, 5e-3}, {}}};
  p.options.spacing = 1e-3;
  p.speed = 100.;
  p.end_time = 7e-6;
  p.history_samples = 60;
  return p;
}

} // namespace

// At the start values (1, 0, 1, 1) the effective model is the naive run: the same state hash.
TEST(EffectiveModel, AtItsStartIsTheNaiveRunBitForBit) {
  const ImpactProblem p = small_column();
  const auto naive = run_impact(p);
  const auto eff = run_effective(p, EffectiveValues{}, {});
  EXPECT_EQ(naive.state_hash, eff.state_hash);
  EXPECT_EQ(naive.history_vx, eff.history_vx);
}

// The profile changes the run (dispersion of the pulse) while the stiffness scale moves the
// first-motion speed as sqrt(scale) (the long-wave speed ~ sqrt(K)), within 1.5 %.
TEST(EffectiveModel, StiffnessScaleMovesTheWaveSpeedAsItsSquareRoot) {
  const ImpactProblem p = small_column();
  EffectiveValues v;
  const auto a = run_effective(p, v, {});
  v.stiffness_scale = 1.21;
  const auto b = run_effective(p, v, {});
  ASSERT_TRUE(a.fit.detected && b.fit.detected);
  EXPECT_NEAR(b.fit.speed / a.fit.speed, 1.1, 0.015);
  v = EffectiveValues{};
  v.micromodulus_exponent = 1.;
  const auto c = run_effective(p, v, {});
  EXPECT_NE(a.history_vx, c.history_vx);
}

// Synthetic data from the deterministic model itself at (stiffness 1.12, exponent 0.8): the
// fit from (1, 0) recovers both (measured: to 5e-9; the data are exact, so the floors are the
// only scale of the residuals).
TEST(EffectiveModel, CalibrationRecoversAKnownProfileFromSyntheticData) {
  const ImpactProblem p = small_column();
  EffectiveValues truth;
  truth.stiffness_scale = 1.12;
  truth.micromodulus_exponent = 0.8;
  const auto t = ensemble_target({observables(run_effective(p, truth, {}))});
  CalibrationOptions o;
  o.fitted = {EffectiveParameter::stiffness_scale, EffectiveParameter::micromodulus_exponent};
  o.use_damage = false;
  const auto r = calibrate_effective_model(p, {}, t, o);
  EXPECT_NEAR(r.values.stiffness_scale, 1.12, 1e-4) << r.status;
  EXPECT_NEAR(r.values.micromodulus_exponent, 0.8, 1e-3) << r.status;
  EXPECT_LT(r.chi2, 1e-2 * r.chi2_start);
  EXPECT_GT(r.evaluations, 3u);
  ASSERT_EQ(r.standard_error.size(), 2u);
  for (double se : r.standard_error) EXPECT_TRUE(std::isfinite(se));
}

// A homogeneous "ensemble" (three identical realizations, standard error 0) calibrates back to
// the homogeneous model from a start away from it.
TEST(EffectiveModel, HomogeneousEnsembleCalibratesToTheHomogeneousModel) {
  const ImpactProblem p = small_column();
  const Observables one = observables(run_impact(p));
  const auto t = ensemble_target({one, one, one});
  EXPECT_EQ(t.realizations, 3u);
  for (std::size_t i = 0; i < one.history_vx.size(); ++i) // 0 but for the mean's round-off
    EXPECT_LE(t.standard_error.history_vx[i], 1e-15 * (1. + std::abs(one.history_vx[i])));
  CalibrationOptions o;
  o.fitted = {EffectiveParameter::stiffness_scale, EffectiveParameter::micromodulus_exponent};
  o.start.stiffness_scale = 0.9;
  o.start.micromodulus_exponent = -0.5;
  const auto r = calibrate_effective_model(p, {}, t, o);
  EXPECT_NEAR(r.values.stiffness_scale, 1., 1e-4) << r.status;
  EXPECT_NEAR(r.values.micromodulus_exponent, 0., 1e-3) << r.status;
  EXPECT_LT(r.chi2, 1e-2 * r.chi2_start);
}

// Means and standard errors (SD / sqrt(n)), a failed fit (NaN) left out of its observable only.
TEST(EffectiveModel, EnsembleTargetStatistics) {
  Observables a, b, c;
  a.history_vx = {1., 2.};
  b.history_vx = {3., 2.};
  c.history_vx = {5., 2.};
  a.wave_speed = 4000.;
  b.wave_speed = NAN;
  c.wave_speed = 4200.;
  const auto t = ensemble_target({a, b, c});
  EXPECT_DOUBLE_EQ(t.mean.history_vx[0], 3.);
  EXPECT_DOUBLE_EQ(t.standard_error.history_vx[0], 2. / std::sqrt(3.));
  EXPECT_DOUBLE_EQ(t.standard_error.history_vx[1], 0.);
  EXPECT_DOUBLE_EQ(t.mean.wave_speed, 4100.);
  EXPECT_DOUBLE_EQ(t.standard_error.wave_speed, std::sqrt(20000.) / std::sqrt(2.));
  c.history_vx.push_back(1.);
  EXPECT_THROW(ensemble_target({a, c}), InvalidParameter);
}

TEST(EffectiveModel, BadOptionsNameTheParameter) {
  CalibrationOptions o;
  o.fitted = {EffectiveParameter::stiffness_scale, EffectiveParameter::stiffness_scale};
  try {
    o.validate();
    FAIL();
  } catch (const InvalidParameter& e) {
    EXPECT_EQ(e.parameter(), "effective_model/fitted_parameters");
  }
  o = CalibrationOptions{};
  o.start.stiffness_scale = -1.;
  try {
    o.validate();
    FAIL();
  } catch (const InvalidParameter& e) {
    EXPECT_EQ(e.parameter(), "CalibrationOptions.start.stiffness_scale");
  }
}

// The long-wave expansion (the kernel's first nonlocal term, eq. (28)) against the lattice's
// exact dispersion relation rho omega^2 = sum c g beta V xi_x^2 / |xi|^3 (1 - cos(k xi_x)),
// summed here at a small wavenumber; its C11 is the solver's predicted long-wave modulus; near
// bonds made stiffer (alpha > 0) shorten the gradient length, far bonds (alpha < 0) lengthen it;
// at alpha = 0 it is within 10 % of the continuum value (analytic).
TEST(EffectiveModel, LongWaveExpansionMatchesTheLatticeDispersionRelation) {
  const double h = 1e-3, delta = 3e-3, V = h * h * h;
  const Stencil st = make_stencil(h, 3., PartialVolume::linear);
  double previous = INFINITY;
  for (double alpha : {-1., 0., 1.}) {
    const auto e = long_wave_expansion(st, h, delta, alpha, 1.);
    const auto g = micromodulus_profile(st, delta, alpha);
    const double k = 0.05 / delta;
    double F = 0.;
    for (std::size_t q = 0; q < st.size(); ++q) {
      const double x = st.offset[q][0] * h, r = st.length[q];
      F += g[q] * st.volume_factor[q] * V * x * x / (r * r * r) * (1. - std::cos(k * x));
    }
    EXPECT_NEAR((e.C11 * k * k - F) / std::pow(k, 4), e.D, 1e-3 * e.D) << alpha;
    SolverOptions o;
    o.spacing = h;
    o.micromodulus_exponent = alpha;
    const Material m = Material::westerly_granite();
    System s({{"block", m, {0, 0, 0}, {h, h, h}, {}}}, o);
    const double c = micromodulus(m.bulk_modulus, delta);
    EXPECT_NEAR(m.density * std::pow(s.predicted_wave_speed(0), 2), c * e.C11, 1e-10 * c * e.C11);
    EXPECT_LT(e.gradient_length(), previous) << alpha;
    // continuum limit of the constant micromodulus: D / C11 = (<cos^6> / <cos^4>) (4 / 72) delta^2
    // = 5/126 delta^2; the 3-spacing lattice with partial volumes gives 6 % less
    const double continuum = std::sqrt(5. / 126.) * delta;
    if (alpha == 0.) {
      EXPECT_NEAR(e.gradient_length(), continuum, 0.1 * continuum);
    }
    previous = e.gradient_length();
  }
}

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

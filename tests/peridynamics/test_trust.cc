// Verification of the trustworthiness fixes (issue: "Trustworthy impact physics"; the kernel
// against its scalar reference is in test_kernel_vs_scalar.cc):
//  - each bond law's force is minus the derivative of its energy (central finite differences);
//  - energy conservation at 4000 m/s without failure at the default safety factor;
//  - the property streams of one realization are independent of each other (rank correlation
//    within 4 standard errors of 0) and shared across cases (common random numbers);
//  - a closed-crack joint transmits the compressive wave, an open one barely does;
//  - the wave-speed fit reports a speed only for a travelling front, with the sampling
//    interval in its standard error.
#include "periscale/peridynamics/bond_models.h"
#include "periscale/peridynamics/heterogeneity.h"
#include "periscale/peridynamics/impact_run.h"
#include "periscale/peridynamics/system.h"
#include "periscale/randomfields/rng.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

using namespace periscale;
using namespace periscale::peridynamics;

// The force law is minus the derivative of the micropotential (central differences), for every
// bond model, inside and beyond the yield stretch (microplastic: at a fixed plastic stretch).
TEST(BondLaws, ForceIsDerivativeOfPotential) {
  const double sy = 2e-4, eps = 1e-9;
  for (double syc : {sy, 3. * sy}) // symmetric (Fig. 6) and a stronger compressive plateau
    for (double p : {0., 1e-4}) {
      for (double s = -8e-4; s <= 8e-4; s += 3.7e-5) {
        auto check = [&](auto law, double e, bool plastic, const char* name) {
          const double pp = plastic ? p : 0.;
          // the plateau dissipates: no potential
          if (plastic && (s - pp > sy || s - pp < -syc)) return;
          const double d =
              (law.potential(s + eps, sy, syc, pp) - law.potential(s - eps, sy, syc, pp)) /
              (2 * eps);
          EXPECT_NEAR(d, e, 1e-6 * sy) << name << " s=" << s << " p=" << pp << " syc=" << syc;
        };
        check(BondLaw<BondModel::elastic_brittle>{},
              BondLaw<BondModel::elastic_brittle>::elastic_stretch(s, sy, syc, 0.), false,
              "elastic");
        check(BondLaw<BondModel::microelastic>{},
              BondLaw<BondModel::microelastic>::elastic_stretch(s, sy, syc, 0.), false,
              "microelastic");
        check(BondLaw<BondModel::microplastic>{},
              BondLaw<BondModel::microplastic>::elastic_stretch(s, sy, syc, p), true,
              "microplastic");
      }
    }
}

// The same through the System: the force on one node equals -dE/dx of the total elastic
// energy (lattice sum), with bonds stretched beyond yield for microelastic.
TEST(BondLaws, SystemForceIsMinusGradientOfElasticEnergy) {
  for (auto model : {BondModel::elastic_brittle, BondModel::microelastic}) {
    const double h = 1e-3;
    SolverOptions o;
    o.spacing = h;
    o.bond_model = model;
    o.contact.enabled = false;
    Material g = Material::westerly_granite();
    g.critical_stretch = 1.; // no failure
    System s({{"block", g, {0, 0, 0}, {7 * h, 7 * h, 7 * h}, {0, 0, 0}}}, o);
    s.finalize();
    for (std::size_t i = 0; i < s.size(); ++i) s.px[i] = s.rx[i] * (1. + 6e-4); // past s_y
    const std::size_t i = 3 * 49 + 3 * 7 + 3;
    s.px[i] += 1e-3 * h;
    s.compute_forces();
    const double f = s.ax[i] * s.density[i] * s.node_volume();
    const double dx = 1e-7 * h, x0 = s.px[i];
    s.px[i] = x0 + dx;
    const double Ep = s.energies().elastic;
    s.px[i] = x0 - dx;
    const double Em = s.energies().elastic;
    s.px[i] = x0;
    const double grad = (Ep - Em) / (2 * dx);
    EXPECT_NEAR(f, -grad, 1e-5 * std::abs(f)) << to_string(model);
  }
}

// Energy at 4000 m/s without failure or yield at the default S = 0.8 (was +3.1 % before the
// contact springs and the travel bound entered the step): conservation law, below 0.5 %. For
// the bond-based model and for the state-based one (whose step is its Gershgorin-type bound).
TEST(TimeStep, EnergyConservedAt4000WithDefaultSafetyFactor) {
  for (BondModel model : {BondModel::elastic_brittle, BondModel::lps}) {
    ImpactProblem p;
    Material steel = Material::steel_4340(), granite = Material::westerly_granite();
    steel.critical_stretch = granite.critical_stretch = 10.;
    p.bodies = {{"impactor", steel, {-4e-3, 0, 0}, {4e-3, 6e-3, 6e-3}, {4000., 0, 0}},
                {"column", granite, {0, 0, 0}, {16e-3, 6e-3, 6e-3}, {0, 0, 0}}};
    p.options.spacing = 1e-3;
    p.options.bond_model = model;
    p.speed = 4000.;
    p.end_time = 3e-6;
    const auto r = run_impact(p);
    EXPECT_EQ(p.options.safety_factor, 0.8);
    EXPECT_LT(std::abs(r.energy_change), 5e-3) << to_string(model);
    EXPECT_GT(r.steps, 20u) << to_string(model);
  }
}

// Rank correlation of the two properties of one realization (Weibull K and s0, m = 0.5): 0
// within 4 standard errors (1/sqrt(n) each); K in the combined case equals K in the K-only case
// (common random numbers across cases).
TEST(Heterogeneity, PropertiesOfOneRealizationAreIndependentAndSharedAcrossCases) {
  SolverOptions o;
  o.spacing = 1e-3;
  System s({{"column", Material::westerly_granite(), {0, 0, 0}, {2e-2, 1e-2, 1e-2}, {}}}, o);
  auto weibull = [](NodeProperty pr, double mean) {
    PropertyFieldSpec f;
    f.property = pr;
    f.marginal = randomfields::Marginal::weibull_with_mean(0.5, mean);
    return f;
  };
  Heterogeneity both, konly;
  both.fields = {weibull(NodeProperty::bulk_modulus, 3.7e10),
                 weibull(NodeProperty::critical_stretch, 2.56e-4)};
  konly.fields = {weibull(NodeProperty::bulk_modulus, 3.7e10)};
  HeterogeneitySampler a(both, s.bodies()[0], 1e-3), b(konly, s.bodies()[0], 1e-3);
  const auto K = a.field_values(0, 20161, 3), S0 = a.field_values(1, 20161, 3);
  EXPECT_EQ(K, b.field_values(0, 20161, 3));
  auto ranks = [](const std::vector<double>& v) {
    std::vector<std::size_t> idx(v.size());
    std::iota(idx.begin(), idx.end(), 0);
    std::sort(idx.begin(), idx.end(), [&](auto x, auto y) { return v[x] < v[y]; });
    std::vector<double> r(v.size());
    for (std::size_t q = 0; q < idx.size(); ++q) r[idx[q]] = double(q);
    return r;
  };
  const auto rk = ranks(K), rs = ranks(S0);
  const double n = double(rk.size()), m = (n - 1) / 2.;
  double sxy = 0., sxx = 0.;
  for (std::size_t q = 0; q < rk.size(); ++q) {
    sxy += (rk[q] - m) * (rs[q] - m);
    sxx += (rk[q] - m) * (rk[q] - m);
  }
  const double spearman = sxy / sxx;
  EXPECT_LT(std::abs(spearman), 4. / std::sqrt(n)) << spearman;
}

namespace {

// 100 m/s (steel impactor of length `impactor`) on a granite column of length L and square
// section W, 1 mm spacing, to 9 us, with the joint js (js.enabled false: the homogeneous column)
// through the column centre; the wave speed is also fitted before and across it, leaving out
// `half_width` on either side of where the centre line crosses it.
ImpactResult joint_column_impact(double impactor, double L, double W, const JointSpec& js,
                                 double half_width = 0.) {
  ImpactProblem p;
  p.bodies = {
      {"impactor", Material::steel_4340(), {-impactor, 0, 0}, {impactor, W, W}, {100., 0, 0}},
      {"column", Material::westerly_granite(), {0, 0, 0}, {L, W, W}, {}}};
  p.options.spacing = 1e-3;
  p.end_time = 9e-6;
  p.joint_x = 0.5 * L;
  p.joint_half_width_x = half_width;
  Heterogeneity het;
  het.joint = js;
  return run_impact(p, [&](System& s) {
    HeterogeneitySampler smp(het, s.bodies()[1], 1e-3);
    smp.apply(s, 1, 1, 0);
  });
}

} // namespace

// A 0 mm joint (45 deg, through the column centre), closed crack (the default): the wave before
// the joint is the homogeneous one (within 2 %) and passes on across it (within 10 %). Open
// faces (contact only, engaging after 10 % strain) delay it badly; before such a joint the fit
// is not the homogeneous one either (the free face reflects the front's foot), so it is not
// compared.
TEST(Joint, ClosedCrackCarriesCompressionOpenFacesDoNot) {
  auto run = [](bool joint, bool closed) {
    JointSpec js;
    js.enabled = joint;
    js.closed = closed;
    return joint_column_impact(4e-3, 32e-3, 8e-3, js);
  };
  const auto hom = run(false, true), closed = run(true, true), open = run(true, false);
  ASSERT_TRUE(std::isfinite(hom.fit_before_joint.speed) &&
              std::isfinite(hom.fit_across_joint.speed));
  EXPECT_NEAR(closed.fit_before_joint.speed, hom.fit_before_joint.speed,
              0.02 * hom.fit_before_joint.speed);
  EXPECT_NEAR(closed.fit_across_joint.speed, hom.fit_across_joint.speed,
              0.10 * hom.fit_across_joint.speed);
  // open faces: the first motion across is late or absent
  if (std::isfinite(open.fit_across_joint.speed)) {
    const double t_hom = hom.tracers.arrival_time(30, 0.1),
                 t_open = open.tracers.arrival_time(30, 0.1);
    EXPECT_TRUE(!std::isfinite(t_open) || t_open > 1.2 * t_hom) << t_open << " vs " << t_hom;
  }
}

// A joint of finite thickness (1.53 mm, paper Table 2, at 45 deg): the nodes inside it have no
// bonds and first move late, by contact (at 1 mm in the paper's column: 22-28 us against 4 us
// for their neighbours). The fits before and across the joint must leave them out (the tracers'
// line, h/2 off the centre, crosses the broken slab within (t/2 + h/2) / cos 45 = 1.79 mm of
// joint_x): before the joint the first-motion speed is then the homogeneous column's within 5 %
// (paper's column at 1 mm, to 9 us: measured 4855 against 4722 m/s, +2.8 %: the nodes next to
// the open faces have lost bonds; with the detached nodes in, the Table 2 study fitted 280 m/s,
// and then "no wave"). Reference: the homogeneous run, same fit range.
TEST(Joint, ThickJointNodesStayOutOfTheFitBeforeTheJoint) {
  auto run = [](bool joint) {
    JointSpec js;
    js.enabled = joint;
    js.thickness = 1.53e-3;
    js.closed = false;
    const auto n = js.normal(); // the tracers' line lies h/2 off the centre in y and z
    return joint_column_impact(10e-3, 40e-3, 20e-3, js,
                               (0.5 * js.thickness + 0.5e-3 * (std::abs(n[1]) + std::abs(n[2]))) /
                                   std::abs(n[0]));
  };
  const auto hom = run(false), thick = run(true);
  ASSERT_TRUE(std::isfinite(hom.fit_before_joint.speed));
  ASSERT_TRUE(std::isfinite(thick.fit_before_joint.speed));
  EXPECT_NEAR(thick.fit_before_joint.speed, hom.fit_before_joint.speed,
              0.05 * hom.fit_before_joint.speed);
  for (double x : thick.fit_before_joint.x) EXPECT_LT(x, 20e-3 - 1.79e-3);
}

// Issue 12 item 6: a fit through arrival times that do not travel must say "no wave" (NaN), not
// report a speed. The tracers sit on the x axis of a 20-node bar; their histories are synthetic,
// so each case below is exactly the situation it names. Reference: the line x = x0 + c t itself.
TEST(WaveSpeedFit, ReportsASpeedOnlyForATravellingFront) {
  const double h = 1e-3;
  SolverOptions o;
  o.spacing = h;
  System s({{"bar", Material::westerly_granite(), {0, 0, 0}, {20 * h, 3 * h, 3 * h}, {0, 0, 0}}},
           o);
  std::vector<std::size_t> nodes;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.ry[i] < 0.6 * h && s.rz[i] < 0.6 * h) nodes.push_back(i);
  ASSERT_EQ(nodes.size(), 20u);
  Tracers tr(s, nodes);
  const std::size_t Q = nodes.size(), samples = 400;
  const double dt = 1e-7, threshold = 1e-3;
  // History in which tracer q first moves (speed 1 m/s) at sample arrival(q); never if < 0.
  auto history = [&](auto arrival) {
    std::vector<double> t(samples), data(samples * Q * 4, 0.);
    for (std::size_t n = 0; n < samples; ++n) {
      t[n] = double(n) * dt;
      for (std::size_t q = 0; q < Q; ++q) {
        const long a = arrival(q);
        if (a >= 0 && long(n) >= a) data[(n * Q + q) * 4 + 1] = data[(n * Q + q) * 4 + 3] = 1.;
      }
    }
    tr.restore(t, data);
  };
  const double c = 4500.; // m/s
  history([&](std::size_t q) { return long(std::lround(tr.reference_x(q) / c / dt)); });
  auto f = fit_wave_speed(tr, threshold, 0., 1.);
  ASSERT_TRUE(f.detected);
  EXPECT_NEAR(f.speed, c, 0.02 * c); // sampling at dt rounds each arrival by <= dt/2
  EXPECT_EQ(f.points, Q);

  // Round-off at rest: every tracer "moves" at the first step (what speed = 1e-9 m/s gave).
  history([](std::size_t) { return 1L; });
  f = fit_wave_speed(tr, threshold, 0., 1.);
  EXPECT_FALSE(f.detected);
  EXPECT_TRUE(std::isnan(f.speed));

  // A front running backwards (slope < 0): reported -2786 m/s before the fix.
  history([&](std::size_t q) { return long(std::lround((20 * h - tr.reference_x(q)) / c / dt)); });
  f = fit_wave_speed(tr, threshold, 0., 1.);
  EXPECT_FALSE(f.detected);
  EXPECT_TRUE(std::isnan(f.speed));
  EXPECT_LT(f.slope, 0.);

  // Arrivals with no trend (scattered, fixed seed): slope within 3 standard errors of 0.
  history([&](std::size_t q) {
    randomfields::Xoshiro256pp rng(randomfields::stream_key(3, q));
    return long(50 + 300 * rng.uniform_open());
  });
  f = fit_wave_speed(tr, threshold, 0., 1.);
  EXPECT_FALSE(f.detected);
  EXPECT_TRUE(std::isnan(f.speed));

  // Two arrivals only: no line to fit.
  history([&](std::size_t q) { return q < 2 ? long(10 * q + 5) : -1L; });
  f = fit_wave_speed(tr, threshold, 0., 1.);
  EXPECT_FALSE(f.detected);
  EXPECT_EQ(f.points, 2u);
}

// Hardening issue item 5: arrivals on a lattice can lie exactly on a line (a standard error of
// 1e-13 m/s from the residuals), yet each is only known to one sampling interval D. Reference:
// the analytic propagation of a uniform error of width D (SD D / sqrt(12)) through the
// least-squares slope, SD = c D / sqrt(12 S_tt).
TEST(WaveSpeedFit, StandardErrorIncludesTheSamplingInterval) {
  const double c = 4371.7, D = 2e-8;
  std::vector<double> x, t;
  for (int q = 0; q < 30; ++q) {
    t.push_back(double(10 + 7 * q) * D);
    x.push_back(c * t.back());
  }
  double mt = 0., stt = 0.;
  for (double v : t) mt += v / double(t.size());
  for (double v : t) stt += (v - mt) * (v - mt);
  const auto exact = fit_arrivals(x, t, 0., 1., 0.);
  ASSERT_TRUE(exact.detected);
  EXPECT_LT(exact.stderr, 1e-6 * c); // the residuals alone: round-off only
  const auto f = fit_arrivals(x, t, 0., 1., D);
  ASSERT_TRUE(f.detected);
  EXPECT_NEAR(f.speed, c, 1e-9 * c);
  EXPECT_NEAR(f.stderr, c * D / std::sqrt(12. * stt), 1e-6 * f.stderr);
  // the speed has not changed with the error: the same line
  EXPECT_EQ(f.speed, exact.speed);
}

// Tracers sampled every D report their arrivals with D as the resolution: for arrivals rounded
// to whole samples, the true speed lies within 3 standard errors of the fit (it did not with the
// residuals alone, whose error fell far below the rounding).
TEST(WaveSpeedFit, TracerFitUncertaintyCoversTheRoundingOfArrivals) {
  const double h = 1e-3;
  SolverOptions o;
  o.spacing = h;
  System s({{"bar", Material::westerly_granite(), {0, 0, 0}, {40 * h, 3 * h, 3 * h}, {0, 0, 0}}},
           o);
  std::vector<std::size_t> nodes;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.ry[i] < 0.6 * h && s.rz[i] < 0.6 * h) nodes.push_back(i);
  Tracers tr(s, nodes);
  const std::size_t Q = nodes.size(), samples = 2000;
  const double dt = 1e-7, c = 4400.; // about 2.3 samples per tracer spacing
  std::vector<double> tt(samples), data(samples * Q * 4, 0.);
  for (std::size_t n = 0; n < samples; ++n) {
    tt[n] = double(n) * dt;
    for (std::size_t q = 0; q < Q; ++q)
      if (double(n) * dt >= tr.reference_x(q) / c)
        data[(n * Q + q) * 4 + 1] = data[(n * Q + q) * 4 + 3] = 1.;
  }
  tr.restore(tt, data);
  const auto f = fit_wave_speed(tr, 1e-3, 0., 1.);
  ASSERT_TRUE(f.detected);
  EXPECT_GT(f.stderr, 0.);
  EXPECT_LT(std::abs(f.speed - c), 3. * f.stderr);
  EXPECT_LT(f.stderr, 0.01 * c); // and it is still a useful bound
}

// The bulk-front estimator's section velocity is the slab's x-momentum over its mass: checked
// against the sums written out here, on a bar with a density that varies node by node.
TEST(SectionArrivals, SectionVelocityIsMomentumOverMass) {
  const double h = 1e-3;
  SolverOptions o;
  o.spacing = h;
  System s({{"bar", Material::westerly_granite(), {0, 0, 0}, {6 * h, 3 * h, 2 * h}, {0, 0, 0}}}, o);
  for (std::size_t i = 0; i < s.size(); ++i) {
    s.density[i] = 2000. + 37. * double(i % 7);
    s.vx[i] = 10. * s.rx[i] / h + double(i % 3); // differs within each slab
  }
  const auto v = section_velocity_x(s, 0);
  ASSERT_EQ(v.size(), 6u);
  for (std::size_t ix = 0; ix < 6; ++ix) {
    double m = 0., p = 0.;
    for (std::size_t i = 0; i < s.size(); ++i)
      if (std::lround(s.rx[i] / h - 0.5) == long(ix)) {
        m += s.density[i];
        p += s.density[i] * s.vx[i];
      }
    EXPECT_NEAR(v[ix], p / m, 1e-12 * std::abs(p / m)) << "slab " << ix;
  }
}

// An elastic pulse (elastic-brittle bonds that cannot fail: s0 = 1) in the paper's column at
// 1 mm, 100 m/s: the cross-section's mean velocity passes 10 % of the impact speed on the
// pulse's rise. Near the axis the pulse is a uniaxial-strain wave at the lattice's long-wave
// speed c_L = sqrt(C11/rho) (the stencil sum, System::predicted_wave_speed: 4679 m/s here);
// toward the free faces (10 mm away) it relaxes to a bar wave, c_bar = sqrt(E/rho) =
// sqrt(5/6) c_L for nu = 1/4 (bond-based). The section average lies between the two (measured
// 4389 m/s); checked within 3 % of that bracket. Reference: the two analytic speeds.
TEST(SectionArrivals, ElasticBulkFrontTravelsBetweenBarAndLongWaveSpeeds) {
  Material granite = Material::westerly_granite();
  granite.critical_stretch = 1.;
  ImpactProblem p;
  p.bodies = {
      {"impactor", Material::steel_4340(), {-5e-3, 0, 0}, {5e-3, 20e-3, 20e-3}, {100., 0, 0}},
      {"column", granite, {0, 0, 0}, {40e-3, 20e-3, 20e-3}, {}}};
  p.options.spacing = 1e-3;
  p.options.bond_model = BondModel::elastic_brittle;
  p.speed = 100.;
  p.end_time = 9e-6; // the front reaches ~38 mm, before the rear-face reflection returns
  p.section_threshold_fraction = 0.1;
  const auto r = run_impact(p);
  const double c_long = r.predicted_wave_speed, c_bar = std::sqrt(5. / 6.) * c_long;
  ASSERT_TRUE(r.section_fit.detected) << r.section_fit.points << " sections";
  EXPECT_GE(r.section_fit.points, 20u);
  EXPECT_GT(r.section_fit.speed, 0.97 * c_bar);
  EXPECT_LT(r.section_fit.speed, 1.03 * c_long);
}

// Bond-based peridynamics verified against independent references: the continuum energy of a
// uniform dilatation (9/2 K s^2) and its exact lattice sum, equilibrium of affine fields, the
// long-wave speed of a plane P wave, the failure and plasticity laws of Fig. 6, momentum and
// energy conservation, the Silling-Askari stable time step, the energy surface correction
// against the bulk lattice sum, thread-count and restart
// reproducibility, and invalid inputs.
#include "periscale/core/errors.h"
#include "periscale/peridynamics/measurements.h"
#include "periscale/peridynamics/system.h"

#include "../expect_parameter.h"

#include "contact_brute_force.h"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <omp.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

using namespace periscale;
using namespace periscale::peridynamics;

namespace {
Material elastic_granite(double s0 = 1.0) {
  Material m = Material::westerly_granite();
  m.critical_stretch = s0;
  return m;
}
SolverOptions quiet(double h = 1e-3, BondModel model = BondModel::elastic_brittle) {
  SolverOptions o;
  o.spacing = h;
  o.bond_model = model;
  o.contact.enabled = false;
  o.partial_volume = PartialVolume::none;
  return o;
}
BodySpec block(std::array<std::size_t, 3> n, double h, Material m = elastic_granite(),
               std::array<double, 3> corner = {0, 0, 0}, std::array<double, 3> v = {0, 0, 0}) {
  return {"block", m, corner, {n[0] * h, n[1] * h, n[2] * h}, v};
}
void affine(System& s, const double F[3][3]) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double X[3] = {s.rx[i], s.ry[i], s.rz[i]};
    s.px[i] = F[0][0] * X[0] + F[0][1] * X[1] + F[0][2] * X[2];
    s.py[i] = F[1][0] * X[0] + F[1][1] * X[1] + F[1][2] * X[2];
    s.pz[i] = F[2][0] * X[0] + F[2][1] * X[1] + F[2][2] * X[2];
  }
}
std::size_t centre_node(const System& s) {
  const auto& b = s.bodies()[0];
  return s.nearest_node({b.origin[0] + (b.n[0] / 2) * s.options().spacing,
                         b.origin[1] + (b.n[1] / 2) * s.options().spacing,
                         b.origin[2] + (b.n[2] / 2) * s.options().spacing});
}
} // namespace

TEST(Peridynamics, StencilHas122NeighboursForHorizon3) {
  EXPECT_EQ(make_stencil(1e-3, 3., PartialVolume::none).size(), 122u);
}

TEST(Peridynamics, UniformDilatationReproducesBulkModulus) {
  const double h = 1e-3, s = 1e-4;
  for (auto pv : {PartialVolume::none, PartialVolume::linear}) {
    auto o = quiet(h);
    o.partial_volume = pv;
    System sys({block({13, 13, 13}, h)}, o);
    sys.finalize();
    const double F[3][3] = {{1 + s, 0, 0}, {0, 1 + s, 0}, {0, 0, 1 + s}};
    affine(sys, F);
    const std::size_t i = centre_node(sys);
    const double W = sys.elastic_energy_density(i);
    // exact lattice sum of the same model (tight)
    const auto st = make_stencil(h, 3., pv);
    const double c = micromodulus(sys.bulk_modulus[i], sys.horizon());
    double lattice = 0.;
    for (std::size_t k = 0; k < st.size(); ++k)
      lattice += 0.25 * c * s * s * st.length[k] * st.volume_factor[k] * h * h * h;
    EXPECT_NEAR(W, lattice, 1e-6 * lattice);
    // continuum limit 9/2 K s^2, loose at a 3-spacing horizon: the lattice sum over-counts by
    // 12.1 % without and under-counts by 10.0 % with the (reduce-only) partial volume; the
    // refinement test below shows the convergence.
    const double continuum = 4.5 * sys.bulk_modulus[i] * s * s;
    EXPECT_NEAR(W, continuum, 0.13 * continuum) << to_string(pv);
  }
}

// The micromodulus profile (SolverOptions::micromodulus_exponent) keeps the bulk modulus: under
// a uniform dilatation the centre node's energy density equals the constant micromodulus's
// lattice sum (the profile's normalization). Under a uniaxial strain the bonds count by their
// direction as well; the lattice's shells have different angular sums, so that energy moves
// with the profile (the profile is not a no-op; in the continuum it would not move).
TEST(Peridynamics, MicromodulusProfileKeepsDilatationEnergy) {
  const double h = 1e-3, s = 1e-4;
  auto energy = [&](double alpha, bool dilatation) {
    auto o = quiet(h);
    o.micromodulus_exponent = alpha;
    System sys({block({13, 13, 13}, h)}, o);
    sys.finalize();
    const double t = dilatation ? s : 0.;
    const double F[3][3] = {{1 + s, 0, 0}, {0, 1 + t, 0}, {0, 0, 1 + t}};
    affine(sys, F);
    return sys.elastic_energy_density(centre_node(sys));
  };
  const double W0 = energy(0., true);
  for (double alpha : {-1., 1., 2.}) {
    EXPECT_NEAR(energy(alpha, true), W0, 1e-10 * W0) << alpha; // roundoff of the stretches
    const double U0 = energy(0., false), U = energy(alpha, false);
    EXPECT_GT(std::abs(U - U0), 1e-4 * U0) << alpha;
  }
}

// The energy surface correction against the same model's bulk lattice sum (exact for a node
// whose bonds all have complete families at both ends, where every factor is 1): under a
// uniform dilatation the uncorrected energy density of a node near a free face falls short of
// the bulk value (bonds missing); the correction brings every such node closer to it.
TEST(Peridynamics, EnergySurfaceCorrectionBringsSurfaceNodesToTheBulkEnergy) {
  const double h = 1e-3, s = 1e-4;
  const double F[3][3] = {{1 + s, 0, 0}, {0, 1 + s, 0}, {0, 0, 1 + s}};
  auto make = [&](SurfaceCorrection sc) {
    auto o = quiet(h);
    o.surface_correction = sc;
    auto sys = std::make_unique<System>(std::vector<BodySpec>{block({13, 13, 13}, h)}, o);
    sys->finalize();
    affine(*sys, F);
    return sys;
  };
  const auto none = make(SurfaceCorrection::none), energy = make(SurfaceCorrection::energy);
  const std::size_t centre = centre_node(*none);
  const double bulk = none->elastic_energy_density(centre);
  // the centre's bonds end at nodes 3 spacings or less away, whose families are complete
  EXPECT_NEAR(energy->elastic_energy_density(centre), bulk, 1e-12 * bulk);
  std::size_t near_face = 0;
  double worst_none = 0., worst_energy = 0.;
  const auto first = none->reference_position(0), last = none->reference_position(none->size() - 1);
  for (std::size_t i = 0; i < none->size(); ++i) {
    const auto r = none->reference_position(i);
    double d = 1.; // distance to the nearest face node layer [spacings]
    for (std::size_t a = 0; a < 3; ++a)
      d = std::min({d, (r[a] - first[a]) / h, (last[a] - r[a]) / h});
    if (d > 0.5) continue; // the nodes on a face (edges and corners included)
    ++near_face;
    const double en = std::abs(none->elastic_energy_density(i) / bulk - 1.),
                 ee = std::abs(energy->elastic_energy_density(i) / bulk - 1.);
    EXPECT_LT(ee, en) << "node " << i;
    worst_none = std::max(worst_none, en);
    worst_energy = std::max(worst_energy, ee);
  }
  EXPECT_EQ(near_face, 13u * 13 * 13 - 11u * 11 * 11);
  EXPECT_GT(worst_none, 0.4); // a corner node has about 1/8 of the bulk family
  std::printf("surface nodes: worst |W/W_bulk - 1| %.3f uncorrected, %.3f corrected\n", worst_none,
              worst_energy);
}

TEST(Peridynamics, AffineDeformationHasZeroNetForceInTheBulk) {
  const double h = 1e-3;
  System sys({block({12, 12, 12}, h)}, quiet(h));
  sys.finalize();
  const double F[3][3] = {{1 + 2e-4, 1e-4, -5e-5}, {3e-5, 1 - 1e-4, 2e-4}, {-1e-4, 6e-5, 1 + 1e-4}};
  affine(sys, F);
  sys.compute_forces();
  const std::size_t i = centre_node(sys);
  // scale: the force of one bond at this strain, divided by the density
  const double one_bond =
      micromodulus(sys.bulk_modulus[i], sys.horizon()) * 2e-4 * h * h * h / sys.density[i];
  EXPECT_LT(std::abs(sys.ax[i]), 1e-8 * one_bond);
  EXPECT_LT(std::abs(sys.ay[i]), 1e-8 * one_bond);
  EXPECT_LT(std::abs(sys.az[i]), 1e-8 * one_bond);
  // a node on a free face is not in equilibrium (the test can fail)
  EXPECT_GT(std::abs(sys.ax[0]) + std::abs(sys.ay[0]) + std::abs(sys.az[0]), 1e-3 * one_bond);
}

TEST(Peridynamics, PredictedLatticeSpeedApproachesContinuumUnderRefinement) {
  // sqrt(9K/(5 rho)): bond-based peridynamics has Poisson ratio 1/4, C11 = 9K/5. The lattice sum
  // oscillates with m = delta/h (which shells fall inside the horizon), so we check the trend
  // between m = 3 and m = 16 rather than monotonicity.
  const Material m = elastic_granite();
  const double continuum = std::sqrt(9. * m.bulk_modulus / (5. * m.density));
  for (auto pv : {PartialVolume::none, PartialVolume::linear}) {
    auto err = [&](double factor) {
      auto o = quiet(1e-3);
      o.horizon_factor = factor;
      o.partial_volume = pv;
      System sys({block({2, 2, 2}, 1e-3, m)}, o);
      return std::abs(sys.predicted_wave_speed() / continuum - 1.);
    };
    const double e3 = err(3.), e16 = err(16.);
    EXPECT_LT(e16, 0.5 * e3) << to_string(pv);
    EXPECT_LT(e16, 0.02) << to_string(pv);
  }
}

TEST(Peridynamics, LaterallyConfinedPlaneWaveTravelsAtPredictedSpeed) {
  // A smooth plane pulse of longitudinal velocity (width 5 horizons: dispersion well below 1 %)
  // in a long bar. Plane-wave kinematics are enforced: after each step every cross-section
  // moves as one in x and not at all laterally (laterally confined, uniaxial strain). The pulse
  // must then travel at sqrt(<C11>/rho), <C11> the lattice sum over the actual bonds averaged
  // over a cross-section — a static quantity, independent of the time integration.
  const double h = 1e-3;
  const std::size_t nx = 260, ny = 8, nz = 8;
  System sys({block({nx, ny, nz}, h)}, quiet(h));
  sys.finalize();
  const auto& b = sys.bodies()[0];
  const std::size_t slab = ny * nz, mid = nx / 2;
  double C11 = 0.;
  const double c = micromodulus(sys.bulk_modulus[0], sys.horizon());
  for (std::size_t q = 0; q < slab; ++q) {
    const std::size_t i = mid * slab + q;
    for (std::size_t k = 0; k < sys.stencil_size(); ++k) {
      if (sys.bond_state[sys.bond_slot(i, k)] == 2) continue; // absent
      const double xx = sys.stencil().offset[k][0] * h, r = sys.stencil().length[k];
      C11 += 0.5 * c * sys.stencil().volume_factor[k] * h * h * h * xx * xx * xx * xx / (r * r * r);
    }
  }
  const double c_pred = std::sqrt(C11 / slab / sys.density[0]);
  const double w = 5. * sys.horizon(), x0 = 90e-3, v0 = 0.1;
  for (std::size_t i = 0; i < sys.size(); ++i)
    sys.vx[i] = v0 * std::exp(-std::pow((sys.rx[i] - x0) / w, 2));
  auto project = [&] {
    for (std::size_t ix = 0; ix < nx; ++ix) {
      double v = 0., u = 0.;
      for (std::size_t q = 0; q < slab; ++q) {
        v += sys.vx[b.first + ix * slab + q] / slab;
        u += (sys.px[b.first + ix * slab + q] - sys.rx[b.first + ix * slab + q]) / slab;
      }
      for (std::size_t q = 0; q < slab; ++q) {
        const std::size_t i = b.first + ix * slab + q;
        sys.vx[i] = v;
        sys.px[i] = sys.rx[i] + u;
        sys.vy[i] = sys.vz[i] = 0.;
        sys.py[i] = sys.ry[i];
        sys.pz[i] = sys.rz[i];
      }
    }
  };
  auto peak = [&] { // velocity-weighted centroid within 2 widths of the right-going maximum
    std::size_t best = 0;
    for (std::size_t ix = mid; ix < nx; ++ix)
      if (sys.vx[ix * slab] > sys.vx[best * slab]) best = ix;
    double num = 0., den = 0.;
    for (std::size_t ix = 0; ix < nx; ++ix) {
      const double x = sys.rx[ix * slab];
      if (std::abs(x - sys.rx[best * slab]) > 2. * w) continue;
      num += x * sys.vx[ix * slab];
      den += sys.vx[ix * slab];
    }
    return num / den;
  };
  auto run_until = [&](double t) {
    while (sys.time() < t) {
      sys.step();
      project();
    }
    return sys.time();
  };
  const double t1 = run_until(3.0 * w / c_pred), x1 = peak();
  const double t2 = run_until(7.5 * w / c_pred), x2 = peak();
  const double c_meas = (x2 - x1) / (t2 - t1);
  EXPECT_NEAR(c_meas, c_pred, 0.01 * c_pred) << "measured " << c_meas << " predicted " << c_pred;
  // and the bulk prediction of the reports is the interior-node value of the same sum
  EXPECT_GT(sys.predicted_wave_speed(), c_pred);
}

TEST(Peridynamics, BondsBreakExactlyPastCriticalStretchAndNeverBelow) {
  const double h = 1e-3, s0 = 2.56e-4;
  for (double f : {1. - 1e-6, 1. + 1e-6}) {
    System sys({block({6, 6, 6}, h, elastic_granite(s0))}, quiet(h));
    sys.finalize();
    const double s = s0 * f;
    const double F[3][3] = {{1 + s, 0, 0}, {0, 1 + s, 0}, {0, 0, 1 + s}};
    affine(sys, F);
    sys.compute_forces();
    const auto d = sys.damage();
    for (double v : d) EXPECT_EQ(v, f < 1 ? 0. : 1.);
  }
}

TEST(Peridynamics, MicroplasticBondKeepsPlasticStretchMicroelasticDoesNot) {
  const double h = 1e-3;
  Material m = elastic_granite();
  m.yield_strength = 9.8e6;
  const double sy = yield_stretch(m.bulk_modulus, m.yield_strength);
  for (auto model : {BondModel::microelastic, BondModel::microplastic}) {
    System sys({block({2, 1, 1}, h, m)}, quiet(h, model)); // two nodes, one bond
    sys.finalize();
    const double c = micromodulus(m.bulk_modulus, sys.horizon());
    const double s1 = 3. * sy;
    sys.px[1] = sys.rx[1] + s1 * h; // load past yield
    sys.compute_forces();
    // on the plateau: force = c s_y V / rho on node 0, towards node 1
    EXPECT_NEAR(sys.ax[0], c * sy * h * h * h / m.density, 1e-9 * c * sy * h * h * h / m.density);
    // Unload to 1.5 s_y. Microplastic: the bond keeps its plastic stretch 2 s_y, so its
    // elastic stretch is -0.5 s_y (compressive force). Microelastic: unloads along the loading
    // curve, still on the plateau (force c s_y).
    sys.px[1] = sys.rx[1] + 1.5 * sy * h;
    sys.compute_forces();
    const double unit = c * sy * h * h * h / m.density;
    const double expected = model == BondModel::microplastic ? -0.5 * unit : unit;
    EXPECT_NEAR(sys.ax[0], expected, 1e-9 * unit) << to_string(model);
    if (model == BondModel::microplastic) {
      std::size_t plus_x = 0, minus_x = 0;
      for (std::size_t k = 0; k < sys.stencil_size(); ++k) {
        const auto& o = sys.stencil().offset[k];
        if (o[1] == 0 && o[2] == 0 && o[0] == 1) plus_x = k;
        if (o[1] == 0 && o[2] == 0 && o[0] == -1) minus_x = k;
      }
      // one plastic stretch per bond: both ends see the same value
      EXPECT_NEAR(sys.plastic_stretch[sys.pair_slot(0, plus_x)], 2. * sy, 1e-15);
      EXPECT_EQ(sys.pair_slot(0, plus_x), sys.pair_slot(1, minus_x));
    }
  }
}

// Asymmetric yield (Material::compressive_yield_ratio = 4): one bond, the plateau values by hand
// from the piecewise-linear law (Fig. 6 with the compressive branch moved to -4 s_y).
TEST(Peridynamics, CompressiveYieldRatioMovesOnlyTheCompressivePlateau) {
  const double h = 1e-3;
  Material m = elastic_granite();
  m.yield_strength = 9.8e6;
  m.compressive_yield_ratio = 4.;
  const double sy = yield_stretch(m.bulk_modulus, m.yield_strength);
  for (auto model : {BondModel::microelastic, BondModel::microplastic}) {
    System sys({block({2, 1, 1}, h, m)}, quiet(h, model));
    sys.finalize();
    const double unit = micromodulus(m.bulk_modulus, sys.horizon()) * sy * h * h * h / m.density;
    auto force_at = [&](double s) { // node 0's acceleration, + towards node 1
      sys.px[1] = sys.rx[1] + s * h;
      sys.compute_forces();
      return sys.ax[0];
    };
    // elastic in compression up to 4 s_y (a symmetric law would sit on its plateau at -s_y)
    EXPECT_NEAR(force_at(-3. * sy), -3. * unit, 1e-9 * unit) << to_string(model);
    EXPECT_NEAR(force_at(-6. * sy), -4. * unit, 1e-9 * unit) << to_string(model);
    // unloading from -6 s_y to -3 s_y: microplastic kept p = -2 s_y (e = -s_y), microelastic
    // is elastic again
    const double back = force_at(-3. * sy);
    EXPECT_NEAR(back, model == BondModel::microplastic ? -unit : -3. * unit, 1e-9 * unit)
        << to_string(model);
    // tension still yields at s_y (microplastic from p = -2 s_y: e = s - p capped at s_y)
    EXPECT_NEAR(force_at(3. * sy), unit, 1e-9 * unit) << to_string(model);
  }
  for (double ratio : {0., -1., 2e6}) {
    Material bad = m;
    bad.compressive_yield_ratio = ratio;
    EXPECT_EQ(invalid_parameter_name([&] { bad.validate("column"); }),
              "column/compressive_yield_ratio")
        << ratio;
  }
}

namespace {
SolverOptions impact_options(BondModel m) {
  SolverOptions o;
  o.spacing = 1e-3;
  o.bond_model = m;
  return o;
}
std::vector<BodySpec> small_impact(double s0_granite = 2.56e-4, double speed = 100.) {
  Material g = Material::westerly_granite();
  g.critical_stretch = s0_granite;
  return {{"impactor", Material::steel_4340(), {-4e-3, 0, 0}, {4e-3, 6e-3, 6e-3}, {speed, 0, 0}},
          {"column", g, {0, 0, 0}, {16e-3, 6e-3, 6e-3}, {0, 0, 0}}};
}
} // namespace

TEST(Peridynamics, MomentumConservedToRoundOffInImpactWithContact) {
  System sys(small_impact(), impact_options(BondModel::microplastic));
  sys.finalize();
  const auto p0 = sys.momentum();
  for (int n = 0; n < 300; ++n) sys.step();
  const auto p1 = sys.momentum();
  EXPECT_GT(sys.contact_pairs(), 0u);
  EXPECT_NEAR(p1[0], p0[0], 1e-11 * std::abs(p0[0]));
  EXPECT_NEAR(p1[1], 0., 1e-11 * std::abs(p0[0]));
  EXPECT_NEAR(p1[2], 0., 1e-11 * std::abs(p0[0]));
  // the impact did transfer momentum into the column
  double column = 0.;
  for (std::size_t i = sys.bodies()[1].first; i < sys.size(); ++i)
    column += sys.node_mass(i) * sys.vx[i];
  EXPECT_GT(column, 0.05 * p0[0]);
}

TEST(Peridynamics, EnergyDriftSmallWithoutFailureOrPlasticity) {
  auto bodies = small_impact(1.0, 20.);
  bodies[0].material.critical_stretch = 1.0;
  System sys(bodies, impact_options(BondModel::elastic_brittle));
  sys.finalize();
  const double E0 = sys.energies().total();
  double worst = 0.;
  for (int n = 0; n < 400; ++n) {
    sys.step();
    if (n % 50 == 49) worst = std::max(worst, std::abs(sys.energies().total() / E0 - 1.));
  }
  EXPECT_LT(worst, 0.01);
  EXPECT_GT(sys.energies().elastic, 0.01 * E0); // energy did move into the bonds
}

TEST(Peridynamics, StableTimeStepMatchesClosedFormSumForInteriorNode) {
  const double h = 1e-3;
  auto o = quiet(h);
  o.partial_volume = PartialVolume::linear;
  System sys({block({12, 12, 12}, h)}, o);
  sys.finalize();
  const auto st = make_stencil(h, 3., PartialVolume::linear);
  const double c = micromodulus(sys.bulk_modulus[0], 3. * h);
  double sum = 0.;
  for (std::size_t k = 0; k < st.size(); ++k)
    sum += st.volume_factor[k] * h * h * h * c / st.length[k];
  const double closed = std::sqrt(2. * sys.density[0] / sum); // Silling & Askari (2005)
  EXPECT_NEAR(sys.node_stable_time_steps()[centre_node(sys)], closed, 1e-12 * closed);
  EXPECT_NEAR(sys.stable_time_step(), closed, 1e-12 * closed);
  EXPECT_NEAR(sys.dt(), 0.8 * closed, 1e-12 * closed);
}

TEST(Peridynamics, SameResultsWithOneAndTwoThreads) {
  auto run = [](int threads) {
    omp_set_num_threads(threads);
    System sys(small_impact(2.56e-4, 400.), impact_options(BondModel::microplastic));
    sys.finalize();
    for (int n = 0; n < 150; ++n) sys.step();
    return sys;
  };
  System a = run(1), b = run(2);
  omp_set_num_threads(2);
  EXPECT_EQ(a.px, b.px);
  EXPECT_EQ(a.vx, b.vx);
  EXPECT_EQ(a.bond_state, b.bond_state);
  EXPECT_EQ(a.plastic_stretch, b.plastic_stretch);
  double damage = 0.;
  for (double d : a.damage()) damage += d;
  EXPECT_GT(damage, 0.); // bonds did break, so the comparison covers failure too
}

class CheckpointRestart : public ::testing::TestWithParam<BondModel> {};

// for the bond-based default and the state-based model (whose m and theta are derived state)
TEST_P(CheckpointRestart, IsBitIdentical) {
  const BondModel model = GetParam();
  // one file per process: ctest runs this test in three processes at once (one per kernel ISA)
  const auto path = (std::filesystem::temp_directory_path() /
                     ("periscale_ckpt_test_" + std::to_string(::getpid()) + ".h5"))
                        .string();
  std::filesystem::remove(path);
  std::filesystem::remove(previous_checkpoint_path(path));
  System ref(small_impact(2.56e-4, 300.), impact_options(model));
  ref.finalize();
  for (int n = 0; n < 80; ++n) {
    ref.step();
    if (n == 39) ref.write_checkpoint(path, "sig");
  }
  System again(small_impact(2.56e-4, 300.), impact_options(model));
  again.finalize();
  EXPECT_FALSE(again.read_checkpoint(path, "other-signature"));
  ASSERT_TRUE(again.read_checkpoint(path, "sig"));
  EXPECT_EQ(again.steps_done(), 40u);
  while (again.steps_done() < 80) again.step();
  EXPECT_EQ(again.px, ref.px);
  EXPECT_EQ(again.vx, ref.vx);
  EXPECT_EQ(again.bond_state, ref.bond_state);
  EXPECT_EQ(again.plastic_stretch, ref.plastic_stretch);
  std::filesystem::remove(path);
  std::filesystem::remove(previous_checkpoint_path(path));
}
INSTANTIATE_TEST_SUITE_P(BondAndStateBased, CheckpointRestart,
                         ::testing::Values(BondModel::microplastic, BondModel::lps));

namespace {
// Changes a checkpoint on disk as an outside writer would (h5py, a bad disk): scales one value
// of /vx, or sets it to NaN, through the HDF5 C API.
void tamper_vx(const std::string& path, double factor, bool nan) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hid_t d = H5Dopen2(f, "/vx", H5P_DEFAULT);
  const hid_t sp = H5Dget_space(d);
  std::vector<double> v(std::size_t(H5Sget_simple_extent_npoints(sp)));
  H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  double& x = v[v.size() / 2];
  x = nan ? NAN : x * factor + (x == 0. ? 1e-9 : 0.);
  H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Sclose(sp);
  H5Dclose(d);
  H5Fclose(f);
}
void set_string_attribute(const std::string& path, const char* name, const std::string& value) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  H5Adelete(f, name);
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, value.size());
  const hid_t sp = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(f, name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, t, value.c_str());
  H5Aclose(a);
  H5Sclose(sp);
  H5Tclose(t);
  H5Fclose(f);
}
std::string temp_checkpoint(const char* tag) {
  const auto p = (std::filesystem::temp_directory_path() /
                  (std::string("periscale_") + tag + "_" + std::to_string(::getpid()) + ".h5"))
                     .string();
  std::filesystem::remove(p);
  std::filesystem::remove(previous_checkpoint_path(p));
  return p;
}
} // namespace

// Hardening issue item 8: one NaN (or a factor 1.0001) written into /vx of a checkpoint was
// trusted (a resume that failed at the first step blaming the physics, or a silently different
// state). The stored state checksum rejects the file: the previous generation is resumed, and
// with both damaged the run starts over. Reference: the undamaged run's own state.
TEST(Checkpoint, DamagedStateFallsBackToThePreviousOne) {
  const std::string path = temp_checkpoint("ckpt_damaged");
  System ref(small_impact(2.56e-4, 300.), impact_options(BondModel::microplastic));
  ref.finalize();
  std::uint64_t hash_at_20 = 0;
  for (int n = 0; n < 40; ++n) {
    ref.step();
    if (n == 19) ref.write_checkpoint(path, "sig"), hash_at_20 = ref.state_hash();
    if (n == 39) ref.write_checkpoint(path, "sig"); // step 20 becomes path.previous
  }
  auto fresh = [] {
    System s(small_impact(2.56e-4, 300.), impact_options(BondModel::microplastic));
    s.finalize();
    return s;
  };
  {
    System s = fresh();
    ASSERT_TRUE(s.read_checkpoint(path, "sig"));
    EXPECT_EQ(s.steps_done(), 40u);
    EXPECT_EQ(s.state_hash(), ref.state_hash());
  }
  tamper_vx(path, 1., true); // NaN
  {
    System s = fresh();
    ASSERT_TRUE(s.read_checkpoint(path, "sig"));
    EXPECT_EQ(s.steps_done(), 20u) << "the damaged file was resumed";
    EXPECT_EQ(s.state_hash(), hash_at_20);
  }
  tamper_vx(previous_checkpoint_path(path), 1.0001, false);
  {
    System s = fresh();
    const auto initial = s.state_hash();
    EXPECT_FALSE(s.read_checkpoint(path, "sig")); // both damaged: start over
    EXPECT_EQ(s.steps_done(), 0u);
    EXPECT_EQ(s.state_hash(), initial);
  }
  std::filesystem::remove(path);
  std::filesystem::remove(previous_checkpoint_path(path));
}

// Hardening issue item 9: a checkpoint written by another kernel (instruction set) resumed
// into a state matching neither kernel's clean run. The file records its kernel; another
// kernel's file is not resumed (the run starts over, bit-identical to a clean run).
TEST(Checkpoint, WrittenByAnotherKernelIsNotResumed) {
  const std::string path = temp_checkpoint("ckpt_isa");
  System ref(small_impact(2.56e-4, 300.), impact_options(BondModel::microplastic));
  ref.finalize();
  for (int n = 0; n < 10; ++n) ref.step();
  ref.write_checkpoint(path, "sig");
  {
    System s(small_impact(2.56e-4, 300.), impact_options(BondModel::microplastic));
    s.finalize();
    ASSERT_TRUE(s.read_checkpoint(path, "sig")); // its own kernel: resumed
  }
  set_string_attribute(path, "kernel_isa", active_kernel_isa() == "generic" ? "avx2" : "generic");
  {
    System s(small_impact(2.56e-4, 300.), impact_options(BondModel::microplastic));
    s.finalize();
    EXPECT_FALSE(s.read_checkpoint(path, "sig"));
    EXPECT_EQ(s.steps_done(), 0u);
  }
  std::filesystem::remove(path);
}

TEST(Peridynamics, FragmentsAndSpallDetection) {
  const double h = 1e-3;
  System sys({block({10, 4, 4}, h)}, quiet(h));
  // cut the bar at x = 7.5 mm: two fragments, the small one at the rear face
  sys.break_bonds_crossing_plane({7.5e-3, 0, 0}, {1, 0, 0});
  sys.finalize();
  const auto frags = find_fragments(sys, 9e-3);
  ASSERT_EQ(frags.size(), 2u);
  EXPECT_EQ(frags[0].nodes, 7u * 16u);
  EXPECT_EQ(frags[1].nodes, 3u * 16u);
  EXPECT_TRUE(frags[1].touches_rear_face);
  EXPECT_TRUE(spalled(frags, 0, 160 * sys.node_mass(0)));
}

TEST(Peridynamics, ImpedanceMatchReproducesPaperParticleSpeeds) {
  // The paper quotes u_p ~ 86.5 m/s (100 m/s) and ~ 2924 m/s (4000 m/s) for steel on granite;
  // with Steinberg's 4340 Hugoniot we expect agreement within 2 %.
  const double u1 =
      impedance_match_particle_speed(steel_4340_hugoniot(), westerly_granite_hugoniot(), 100.);
  const double u2 =
      impedance_match_particle_speed(steel_4340_hugoniot(), westerly_granite_hugoniot(), 4000.);
  EXPECT_NEAR(u1, 86.5, 0.02 * 86.5);
  EXPECT_NEAR(u2, 2924., 0.02 * 2924.);
  // equal pressures at the solution (the definition)
  const auto g = westerly_granite_hugoniot(), s = steel_4340_hugoniot();
  EXPECT_NEAR(g.density * (g.c0 + g.s * u1) * u1,
              s.density * (s.c0 + s.s * (100 - u1)) * (100 - u1), 1e-6 * 5e8);
}

TEST(Peridynamics, InvalidInputsNameTheParameter) {
  auto name_of = [](auto f) { return invalid_parameter_name(f); };
  auto bad_material = [](auto edit) {
    Material m = Material::westerly_granite();
    edit(m);
    System s({{"granite", m, {0, 0, 0}, {4e-3, 4e-3, 4e-3}, {0, 0, 0}}}, quiet());
  };
  EXPECT_EQ(name_of([&] { bad_material([](Material& m) { m.density = -1; }); }), "granite/density");
  EXPECT_EQ(name_of([&] { bad_material([](Material& m) { m.critical_stretch = 0; }); }),
            "granite/critical_stretch");
  EXPECT_EQ(name_of([] {
              auto o = quiet();
              o.horizon_factor = 0.5; // horizon < spacing
              System s({block({4, 4, 4}, 1e-3)}, o);
            }),
            "discretization/horizon_factor");
  EXPECT_EQ(name_of([] {
              auto o = quiet();
              o.safety_factor = 0.;
              System s({block({4, 4, 4}, 1e-3)}, o);
            }),
            "solver/safety_factor");
  EXPECT_EQ(name_of([] {
              System s({block({4, 4, 4}, 1e-3),
                        {"second", elastic_granite(), {2e-3, 0, 0}, {4e-3, 4e-3, 4e-3}, {0, 0, 0}}},
                       quiet());
            }),
            "geometry/second/corner");
  EXPECT_EQ(name_of([] {
              System s({block({4, 4, 4}, 1e-3)}, quiet());
              s.density[5] = -2.;
              s.finalize();
            }),
            "block/density");
}

TEST(Peridynamics, ContactListMatchesBruteForceDenseAndSparse) {
  // Verlet list = all ordered pairs with r < min(0.9 |X_i - X_j|, 1.35 h) + skin; dense grid when
  // compact, hashed cells when a body is far away; perturbed lattices with displacements small
  // enough for the search to skip a body's own pairs ("quiet") and large enough that it cannot.
  const double h = 1e-3;
  struct Case {
    double far, perturbation, displacement; // [m], [spacings], [spacings]
  };
  for (const Case c :
       {Case{0., 0., 0.}, Case{1., 0., 0.}, Case{0., 0.2, 0.05}, Case{0., 0.2, 0.9}}) {
    SolverOptions o = impact_options(BondModel::elastic_brittle);
    std::vector<BodySpec> bodies{
        {"a", Material::westerly_granite(), {0, 0, 0}, {4e-3, 4e-3, 4e-3}, {0, 0, 0}},
        {"b", Material::steel_4340(), {4e-3, 0, 0}, {3e-3, 4e-3, 4e-3}, {0, 0, 0}}};
    if (c.far > 0)
      bodies.push_back({"c",
                        Material::westerly_granite(),
                        {c.far, c.far, c.far},
                        {3e-3, 3e-3, 3e-3},
                        {0, 0, 0}});
    System sys(bodies, o);
    const std::vector<double> lx = sys.rx, ly = sys.ry, lz = sys.rz; // lattice positions
    if (c.perturbation > 0) sys.perturb_reference_positions(c.perturbation, 7);
    sys.finalize();
    for (std::size_t i = 0; i < sys.size(); ++i) { // deterministic pseudo-random displacement
      const double u = c.displacement * h;
      sys.px[i] += u * std::sin(1.3 * double(i));
      sys.py[i] += u * std::cos(2.1 * double(i));
      sys.pz[i] += u * std::sin(0.7 * double(i) + 1.);
    }
    sys.compute_forces(); // builds the list from the displaced positions
    const auto [brute, same_body_pairs] =
        brute_force_contact_pairs(sys, lx, ly, lz, sys.px, sys.py, sys.pz);
    EXPECT_EQ(sys.contact_pairs(), brute)
        << c.far << " " << c.perturbation << " " << c.displacement;
    EXPECT_GT(brute, 0u);
    // the largest displacement brings non-family pairs of one body within reach
    if (c.displacement > 0.5) {
      EXPECT_GT(same_body_pairs, 0u);
    }
  }
}

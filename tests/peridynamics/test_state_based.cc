// Verification of the state-based model (linear peridynamic solid, LPS; Silling et al. 2007):
//  - an exact relation to bond-based peridynamics: for nu = 1/4 (3K = 5G) and omega = delta/|xi|
//    the LPS pair force is the bond-based one with micromodulus c = 30 G delta / m, node by node
//    wherever the families are complete;
//  - affine strains: pure dilatation gives K theta^2 / 2 exactly, simple shear the lattice sum of
//    eq. (40) and, within the lattice's anisotropy, the continuum G gamma^2 / 2;
//  - force = -grad of the elastic energy (central differences) on a perturbed, heterogeneous
//    lattice with broken and closed-crack bonds;
//  - conservation: momentum to round-off in an impact with contact, one vs two threads
//    bit-identical (the energy at 4000 m/s at the default safety factor, which checks the
//    time-step bound: TimeStep.EnergyConservedAt4000WithDefaultSafetyFactor in test_trust.cc);
//  - plane P- and S-waves at the lattice's sqrt(C11 / rho) and sqrt(C66 / rho), within 4 % of
//    the continuum sqrt((K + 4G/3) / rho) and sqrt(G / rho) (4 %, 5 %), converging to them
//    under refinement at a fixed horizon (delta / h = 3 ... 8: below 1 % at 8);
//  - heterogeneous K, G: bar speeds between the Reuss and Voigt averages (Hill 1952), with
//    series and parallel laminates at the two limits;
//  - an independent code: LAMMPS pair_style peri/lps (and peri/pmb for the bond-based model;
//    Debian's lammps, installed by install-deps.sh --test) on the same lattice, velocity pulse
//    and step gives the same velocities node by node, to 1e-8 m/s of a 1 m/s pulse.
#include "periscale/peridynamics/bond_models.h"
#include "periscale/peridynamics/heterogeneity.h"
#include "periscale/peridynamics/impact_run.h"
#include "periscale/peridynamics/system.h"
#include "periscale/randomfields/rng.h"

#include <gtest/gtest.h>
#include <omp.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>

using namespace periscale;
using namespace periscale::peridynamics;

namespace {

SolverOptions lps_options(double h = 1e-3) {
  SolverOptions o;
  o.spacing = h;
  o.bond_model = BondModel::lps;
  return o;
}

// Nodes at least `layers` spacings from every face of a cube body of n^3 nodes.
std::vector<std::size_t> interior(std::size_t n, std::size_t layers) {
  std::vector<std::size_t> out;
  for (std::size_t i = layers; i + layers < n; ++i)
    for (std::size_t j = layers; j + layers < n; ++j)
      for (std::size_t k = layers; k + layers < n; ++k) out.push_back((i * n + j) * n + k);
  return out;
}

std::vector<BodySpec> column_impact(double speed, double column_length, double s0 = 2.56e-4) {
  Material g = Material::westerly_granite(), steel = Material::steel_4340();
  g.critical_stretch = s0;
  return {{"impactor", steel, {-4e-3, 0, 0}, {4e-3, 6e-3, 6e-3}, {speed, 0, 0}},
          {"column", g, {0, 0, 0}, {column_length, 6e-3, 6e-3}, {0, 0, 0}}};
}

// The lattice's long-wave S-wave speed sqrt(C66 / rho), C66 = 15 G / m sum_k omega beta V
// (xi_x xi_y / |xi|)^2 over the stencil (the P-wave one is System::predicted_wave_speed).
double lattice_shear_wave_speed(const System& s, const Material& g) {
  const double h = s.options().spacing, delta = s.horizon();
  const bool one = s.options().influence_function == InfluenceFunction::one;
  double m = 0., c66 = 0.;
  for (std::size_t k = 0; k < s.stencil_size(); ++k) {
    const auto& off = s.stencil().offset[k];
    const double r = s.stencil().length[k];
    const double bV = (one ? 1. : delta / r) * s.stencil().volume_factor[k] * s.node_volume();
    const double xy = off[0] * off[1] * h * h / r;
    m += bV * r * r;
    c66 += bV * xy * xy;
  }
  return std::sqrt(15. * g.shear_modulus / m * c66 / g.density);
}

// Phase speed of a plane wave u = A cos(k (x - x_c)) along x (P) or y (S, transverse) from the
// force it puts on node c (which must see complete families out to 2 delta).
double plane_wave_phase_speed(System& s, std::size_t c, double wavelength, bool transverse) {
  const double k = 2. * M_PI / wavelength, A = 1e-9 * s.options().spacing;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double u = A * std::cos(k * (s.rx[i] - s.rx[c]));
    s.px[i] = s.rx[i] + (transverse ? 0. : u);
    s.py[i] = s.ry[i] + (transverse ? u : 0.);
    s.pz[i] = s.rz[i];
  }
  s.compute_forces();
  return std::sqrt(-(transverse ? s.ay[c] : s.ax[c]) / A) / k;
}

} // namespace

TEST(StateBased, PoissonQuarterWithInverseDistanceInfluenceIsBondBased) {
  const double h = 1e-3;
  const std::size_t n = 15;
  Material g = Material::westerly_granite();
  g.critical_stretch = 1.;
  g.shear_modulus = 0.6 * g.bulk_modulus; // 3K = 5G
  SolverOptions o = lps_options(h);
  o.influence_function = InfluenceFunction::inverse_distance;
  o.contact.enabled = false;
  const BodySpec block{"block", g, {0, 0, 0}, {n * h, n * h, n * h}, {}};
  System lps({block}, o);
  lps.finalize();
  // the interior weighted volume m (lattice sum) fixes the equivalent micromodulus
  const std::size_t centre = (7 * n + 7) * n + 7;
  const double m = lps.weighted_volume_and_dilatation(centre)[0];
  const double c = 30. * g.shear_modulus * lps.horizon() / m;
  Material gb = g;
  gb.bulk_modulus = c * M_PI * std::pow(lps.horizon(), 4) / 18.; // micromodulus(K) = c
  SolverOptions ob = o;
  ob.bond_model = BondModel::elastic_brittle;
  System bb({{"block", gb, {0, 0, 0}, {n * h, n * h, n * h}, {}}}, ob);
  bb.finalize();
  for (System* s : {&lps, &bb}) {
    for (std::size_t i = 0; i < s->size(); ++i) {
      randomfields::Xoshiro256pp rng(randomfields::stream_key(21, i));
      s->px[i] = s->rx[i] + 1e-4 * h * (2. * rng.uniform_open() - 1.);
      s->py[i] = s->ry[i] + 1e-4 * h * (2. * rng.uniform_open() - 1.);
      s->pz[i] = s->rz[i] + 1e-4 * h * (2. * rng.uniform_open() - 1.);
    }
    s->compute_forces();
  }
  // complete families at i and at every neighbour of i: 2 delta from the faces
  const auto nodes = interior(n, 6);
  ASSERT_EQ(nodes.size(), 27u);
  for (std::size_t i : nodes) {
    const double fb = std::hypot(bb.ax[i], bb.ay[i], bb.az[i]) * g.density;
    ASSERT_GT(fb, 0.);
    EXPECT_NEAR(lps.ax[i] * lps.density[i], bb.ax[i] * bb.density[i], 1e-10 * fb) << i;
    EXPECT_NEAR(lps.ay[i] * lps.density[i], bb.ay[i] * bb.density[i], 1e-10 * fb) << i;
    EXPECT_NEAR(lps.az[i] * lps.density[i], bb.az[i] * bb.density[i], 1e-10 * fb) << i;
  }
  // and near a free face the state-based node differs (its m is smaller): not a tautology
  const std::size_t face = (0 * n + 7) * n + 7;
  EXPECT_GT(std::abs(lps.ax[face] - bb.ax[face]), 1e-3 * std::abs(bb.ax[face]));
  // the stable-step bounds agree there too (the same stiffness sum)
  const auto dl = lps.node_stable_time_steps(), db = bb.node_stable_time_steps();
  EXPECT_NEAR(dl[centre], db[centre], 1e-12 * db[centre]);
}

TEST(StateBased, AffineStrainEnergyDensity) {
  const double h = 1e-3;
  const std::size_t n = 9;
  Material g = Material::westerly_granite();
  g.critical_stretch = 1.;
  SolverOptions o = lps_options(h);
  o.contact.enabled = false;
  System s({{"block", g, {0, 0, 0}, {n * h, n * h, n * h}, {}}}, o);
  s.finalize();
  const std::size_t i = (4 * n + 4) * n + 4; // complete family
  const double K = g.bulk_modulus, G = g.shear_modulus;
  // pure dilatation eps: theta = 3 eps exactly (cubic lattice sum), no deviatoric part
  const double eps = 1e-5;
  for (std::size_t q = 0; q < s.size(); ++q) {
    s.px[q] = s.rx[q] * (1. + eps);
    s.py[q] = s.ry[q] * (1. + eps);
    s.pz[q] = s.rz[q] * (1. + eps);
  }
  EXPECT_NEAR(s.weighted_volume_and_dilatation(i)[1], 3. * eps, 1e-12);
  EXPECT_NEAR(s.elastic_energy_density(i), 0.5 * K * 9. * eps * eps, 1e-9 * K * eps * eps);
  // simple shear gamma in x-y: the lattice sum W = 15 G / (2 m) sum omega beta V (xi_x xi_y /
  // |xi|)^2 gamma^2 (theta = 0 to first order), and the continuum G gamma^2 / 2
  const double gamma = 1e-6;
  for (std::size_t q = 0; q < s.size(); ++q) {
    s.px[q] = s.rx[q] + gamma * s.ry[q];
    s.py[q] = s.ry[q];
    s.pz[q] = s.rz[q];
  }
  double m = 0., sum = 0.;
  for (std::size_t k = 0; k < s.stencil_size(); ++k) {
    const auto& off = s.stencil().offset[k];
    const double r = s.stencil().length[k], bV = s.stencil().volume_factor[k] * s.node_volume();
    const double xy = off[0] * off[1] * h * h / r;
    m += bV * r * r;
    sum += bV * xy * xy;
  }
  const double lattice = 7.5 * G / m * sum * gamma * gamma;
  const double W = s.elastic_energy_density(i);
  EXPECT_NEAR(W, lattice, 1e-5 * lattice);
  const double continuum = 0.5 * G * gamma * gamma;
  EXPECT_NEAR(W, continuum, 0.10 * continuum); // cubic lattice, delta = 3h: anisotropy < 10 %
  // predicted (lattice) C11 close to K + 4G/3
  const double c_cont = std::sqrt((K + 4. * G / 3.) / g.density);
  EXPECT_NEAR(s.predicted_wave_speed(0), c_cont, 0.05 * c_cont);
}

TEST(StateBased, ForceIsMinusGradientOfEnergyOnFracturedHeterogeneousLattice) {
  const double h = 1e-3;
  SolverOptions o = lps_options(h);
  o.contact.enabled = false;
  Material g = Material::westerly_granite();
  g.critical_stretch = 1.;
  System s({{"block", g, {0, 0, 0}, {8 * h, 7 * h, 7 * h}, {}}}, o);
  for (std::size_t i = 0; i < s.size(); ++i) {
    randomfields::Xoshiro256pp rng(randomfields::stream_key(31, i));
    s.bulk_modulus[i] *= 0.5 + rng.uniform_open();
    s.shear_modulus[i] *= 0.3 + 2. * rng.uniform_open();
  }
  s.perturb_reference_positions(0.2, 5);
  s.break_bonds_through_slab({3.5 * h, 3.5 * h, 3.5 * h}, {1, 1, 0}, 0., -1, bond_cut);
  s.break_bonds_through_slab({6.5 * h, 3.5 * h, 3.5 * h}, {1, 0, 1}, 0., -1, bond_broken);
  s.finalize();
  for (std::size_t i = 0; i < s.size(); ++i) { // compress along x (closed crack active) + noise
    randomfields::Xoshiro256pp rng(randomfields::stream_key(32, i));
    s.px[i] = s.rx[i] * (1. - 2e-4) + 1e-4 * h * (2. * rng.uniform_open() - 1.);
    s.py[i] = s.ry[i] + 1e-4 * h * (2. * rng.uniform_open() - 1.);
    s.pz[i] = s.rz[i] + 1e-4 * h * (2. * rng.uniform_open() - 1.);
  }
  s.compute_forces();
  std::size_t checked = 0;
  for (std::size_t i : {std::size_t(0), std::size_t(3 * 49 + 3 * 7 + 3), std::size_t(200),
                        std::size_t(5 * 49 + 2 * 7 + 6)}) {
    for (int a = 0; a < 3; ++a) {
      std::vector<double>* pos[3] = {&s.px, &s.py, &s.pz};
      const std::vector<double>* acc[3] = {&s.ax, &s.ay, &s.az};
      const double f = (*acc[a])[i] * s.density[i] * s.node_volume();
      const double d = 1e-6 * h, x0 = (*pos[a])[i];
      (*pos[a])[i] = x0 + d;
      const double Ep = s.energies().elastic;
      (*pos[a])[i] = x0 - d;
      const double Em = s.energies().elastic;
      (*pos[a])[i] = x0;
      const double grad = (Ep - Em) / (2. * d);
      EXPECT_NEAR(f, -grad, 1e-5 * std::abs(f) + 1e-12) << "node " << i << " axis " << a;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 12u);
}

TEST(StateBased, MomentumConservedAndThreadCountIndependent) {
  auto run = [](int threads) {
    omp_set_num_threads(threads);
    System sys(column_impact(400., 16e-3), lps_options());
    sys.finalize();
    const auto p0 = sys.momentum();
    for (int n = 0; n < 150; ++n) sys.step();
    const auto p1 = sys.momentum();
    EXPECT_GT(sys.contact_pairs(), 0u);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(p1[a], p0[a], 1e-11 * std::abs(p0[0])) << a;
    return sys;
  };
  System a = run(1), b = run(2);
  omp_set_num_threads(2);
  EXPECT_EQ(a.state_hash(), b.state_hash());
  EXPECT_EQ(a.px, b.px);
  double damage = 0.;
  for (double d : a.damage()) damage += d;
  EXPECT_GT(damage, 0.); // failure happened, so the comparison covers it
}

// A random bulk modulus carries G at the body's Poisson ratio (heterogeneity.cc).
TEST(StateBased, RandomBulkModulusCarriesShearModulus) {
  SolverOptions o = lps_options();
  System s({{"column", Material::westerly_granite(), {0, 0, 0}, {8e-3, 4e-3, 4e-3}, {}}}, o);
  Heterogeneity het;
  PropertyFieldSpec f;
  f.property = NodeProperty::bulk_modulus;
  f.marginal = randomfields::Marginal::weibull_with_mean(2., 3.7e10);
  het.fields = {f};
  HeterogeneitySampler(het, s.bodies()[0], 1e-3).apply(s, 0, 7, 0);
  const Material g = Material::westerly_granite();
  double spread = 0.;
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_NEAR(s.shear_modulus[i] / s.bulk_modulus[i], g.shear_modulus / g.bulk_modulus, 1e-14);
    spread = std::max(spread, std::abs(s.bulk_modulus[i] / 3.7e10 - 1.));
  }
  EXPECT_GT(spread, 0.1);
}

// Plane waves (a standing cosine along x in the interior of a block, no failure, no contact):
// the phase speed sqrt(-a / u) / k at long wavelength is the lattice's sqrt(C11 / rho) for the
// P-wave (u along x) and sqrt(C66 / rho) for the S-wave (u along y), C66 = 15 G / m sum omega
// beta V (xi_x xi_y / |xi|)^2 (lattice sums); within 4 % and 5 % of the continuum sqrt((K +
// 4G/3) / rho) and sqrt(G / rho) at delta = 3h; phase speed falls as the wavelength nears the
// horizon (normal dispersion).
TEST(StateBased, PlanePAndSWaveSpeeds) {
  const double h = 1e-3;
  const std::size_t nx = 41, n = 13, c = (20 * n + 6) * n + 6; // c: 2 delta from every face
  Material g = Material::westerly_granite();
  g.critical_stretch = 1.;
  SolverOptions o = lps_options(h);
  o.contact.enabled = false;
  System s({{"block", g, {0, 0, 0}, {nx * h, n * h, n * h}, {}}}, o);
  s.finalize();
  const double cp_lattice = s.predicted_wave_speed(0), cs_lattice = lattice_shear_wave_speed(s, g);
  const double cp = std::sqrt((g.bulk_modulus + 4. * g.shear_modulus / 3.) / g.density);
  const double cs = std::sqrt(g.shear_modulus / g.density);
  EXPECT_NEAR(cp_lattice, cp, 0.04 * cp);
  EXPECT_NEAR(cs_lattice, cs, 0.05 * cs); // measured: P -3.2 %, S +4.1 % (cubic lattice, 3h)
  auto phase_speed = [&](double wavelength, bool transverse) {
    return plane_wave_phase_speed(s, c, wavelength, transverse);
  };
  const double p40 = phase_speed(40. * h, false), s40 = phase_speed(40. * h, true);
  EXPECT_NEAR(p40, cp_lattice, 0.01 * cp_lattice);
  EXPECT_NEAR(s40, cs_lattice, 0.01 * cs_lattice);
  EXPECT_LT(phase_speed(10. * h, false), p40);
  EXPECT_LT(phase_speed(10. * h, true), s40);
}

// Refinement at a fixed horizon (delta = 3 mm, delta / h = 3 ... 8: the m-convergence of
// peridynamics, Bobaru et al. 2009): the lattice's long-wave P and S speeds, sqrt(C11 / rho) and
// sqrt(C66 / rho) from the stencil sums, approach the continuum sqrt((K + 4G/3) / rho) and
// sqrt(G / rho) for both influence functions. At delta / h = 3 the cubic lattice's anisotropy
// leaves -3 % (P) and +4 % (S); the test asserts the errors at delta / h = 8 are below 1 % and
// at most half of those at 3, and that the plane-wave phase speed of a 40 h wave (the force
// on a node, not only the sums) is the lattice's own within 1 % at delta / h = 3 and 4.
// Measured (omega = 1): P -3.21, -0.90, -0.89, -0.30 %; S +4.08, +1.18, +1.16, +0.40 % at
// delta / h = 3, 4, 6, 8 (not monotone: the lattice shells enter the horizon in steps).
TEST(StateBased, PAndSWaveSpeedsConvergeUnderRefinementAtFixedHorizon) {
  const double delta = 3e-3;
  Material g = Material::westerly_granite();
  g.critical_stretch = 1.;
  const double cp = std::sqrt((g.bulk_modulus + 4. * g.shear_modulus / 3.) / g.density);
  const double cs = std::sqrt(g.shear_modulus / g.density);
  for (auto influence : {InfluenceFunction::one, InfluenceFunction::inverse_distance}) {
    std::map<int, std::array<double, 2>> error; // delta / h -> relative P, S error
    for (int ratio : {3, 4, 6, 8}) {
      const double h = delta / ratio;
      SolverOptions o = lps_options(h);
      o.horizon_factor = ratio;
      o.influence_function = influence;
      o.contact.enabled = false;
      // The phase speed needs a centre node 2 delta from every face (its neighbours' dilatations
      // must see complete families); the sums alone need delta. Phase speeds for delta/h <= 4
      // (35^3 nodes with ~2100 bonds each at delta/h = 8 would take ~1 GB).
      const bool phase = ratio <= 4;
      const std::size_t n = (phase ? 4 : 2) * ratio + 3;
      System s({{"block", g, {0, 0, 0}, {n * h, n * h, n * h}, {}}}, o);
      s.finalize();
      const double cp_lattice = s.predicted_wave_speed(0);
      const double cs_lattice = lattice_shear_wave_speed(s, g);
      error[ratio] = {cp_lattice / cp - 1., cs_lattice / cs - 1.};
      // phase speeds of a plane wave of wavelength 40 h from the force on the centre node
      const std::size_t c = ((n / 2) * n + n / 2) * n + n / 2;
      if (phase) {
        EXPECT_NEAR(plane_wave_phase_speed(s, c, 40. * h, false), cp_lattice, 0.01 * cp_lattice)
            << ratio;
        EXPECT_NEAR(plane_wave_phase_speed(s, c, 40. * h, true), cs_lattice, 0.01 * cs_lattice)
            << ratio;
      }
      std::printf("%s, delta/h = %d: P %+.3f %%, S %+.3f %%\n", to_string(influence).c_str(), ratio,
                  100. * error[ratio][0], 100. * error[ratio][1]);
    }
    for (int w = 0; w < 2; ++w) {
      EXPECT_LT(std::abs(error[8][w]), 0.01) << (w ? "S" : "P") << " " << to_string(influence);
      EXPECT_LT(std::abs(error[8][w]), 0.5 * std::abs(error[3][w]))
          << (w ? "S" : "P") << " " << to_string(influence);
    }
  }
}

namespace {

// Bar speed of a free granite bar (80 x 6 x 6 nodes, 1 mm, lps, no failure, no contact) whose
// node moduli are (K, G) * a_i: released from the fundamental free-free mode u = A cos(pi x / L),
// the mode's amplitude q(t) = sum u_x cos(pi x / L) / sum cos^2 first crosses zero at a quarter
// period T/4 = L / (2 c) (linear interpolation between the two steps around it; the projection
// ignores the fast lateral ringing of the thin bar, which the kinetic energy does not). dt is
// fixed for every bar so that the time discretization is alike.
double fundamental_bar_speed(const std::vector<double>& a, double dt) {
  const double h = 1e-3, L = 80e-3;
  Material g = Material::westerly_granite();
  g.critical_stretch = 1.;
  SolverOptions o = lps_options(h);
  o.contact.enabled = false;
  System s({{"bar", g, {0, 0, 0}, {L, 6 * h, 6 * h}, {}}}, o);
  for (std::size_t i = 0; i < s.size(); ++i) {
    s.bulk_modulus[i] *= a[i];
    s.shear_modulus[i] *= a[i];
  }
  s.finalize();
  s.set_time_step(dt);
  auto amplitude = [&] {
    double num = 0., den = 0.;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double phi = std::cos(M_PI * s.rx[i] / L);
      num += (s.px[i] - s.rx[i]) * phi;
      den += phi * phi;
    }
    return num / den;
  };
  for (std::size_t i = 0; i < s.size(); ++i)
    s.px[i] = s.rx[i] + 1e-7 * std::cos(M_PI * s.rx[i] / L);
  double previous = amplitude();
  for (int n = 1; n < 100000; ++n) {
    s.step();
    const double q = amplitude();
    if (q <= 0.) return L / (2. * (n - 1 + previous / (previous - q)) * dt);
    previous = q;
  }
  return std::nan("");
}

} // namespace

// Heterogeneous K, G fields bracket the wave speed between the Voigt and Reuss averages
// (Hill 1952): the node moduli are (K, G) * a with a = 0.5 or 1.5 (same Poisson ratio, so the
// averages of the moduli are <a> = 1 and <1/a>^-1 = 0.75 times the rock's), arranged as
//  - layers 8 mm thick normal to the bar (in series: the continuum bar speed is Reuss's),
//  - layers 3 mm thick along the bar (in parallel: Voigt's),
//  - uncorrelated per node (fixed seed): between the two laminates,
// against homogeneous bars with a = 1 (Voigt) and a = 0.75 (Reuss), all by the same estimator
// in the same geometry. Asserted: c_Reuss <= c_series < c_random < c_parallel <= c_Voigt, each
// laminate within 5 % of its continuum limit (the horizon smooths the interfaces). Measured:
// Reuss 4625, series 4813 (+4.1 %), random 5274, parallel 5324 (-0.2 %), Voigt 5336 m/s; the
// homogeneous pair's ratio 1.1537 is sqrt(1 / 0.75) = 1.1547 to 0.1 %.
TEST(StateBased, HeterogeneousModuliBracketWaveSpeedBetweenVoigtAndReuss) {
  const double h = 1e-3;
  const std::size_t nx = 80, ny = 6, nz = 6, N = nx * ny * nz; // N: the bar's nodes
  randomfields::Xoshiro256pp rng(randomfields::stream_key(20161, 7));
  std::vector<double> random(N);
  for (double& v : random) v = rng.uniform_open() < 0.5 ? 0.5 : 1.5;
  Material g = Material::westerly_granite();
  SolverOptions o = lps_options(h);
  o.contact.enabled = false;
  System probe({{"bar", g, {0, 0, 0}, {nx * h, ny * h, nz * h}, {}}}, o);
  auto by_position = [&](auto rule) {
    std::vector<double> a(probe.size());
    for (std::size_t i = 0; i < probe.size(); ++i)
      a[i] = rule(std::size_t(probe.rx[i] / h), std::size_t(probe.ry[i] / h),
                  std::size_t(probe.rz[i] / h));
    return a;
  };
  const auto series =
      by_position([](std::size_t i, std::size_t, std::size_t) { return (i / 8) % 2 ? 1.5 : 0.5; });
  const auto parallel =
      by_position([](std::size_t, std::size_t j, std::size_t) { return (j / 3) % 2 ? 1.5 : 0.5; });
  // dt: 0.8 of the stiffest bar's stable step (a = 1.5 everywhere).
  probe.bulk_modulus.assign(probe.size(), 1.5 * g.bulk_modulus);
  probe.shear_modulus.assign(probe.size(), 1.5 * g.shear_modulus);
  probe.finalize();
  const double dt = 0.8 * probe.stable_time_step();
  const double voigt = fundamental_bar_speed(std::vector<double>(N, 1.), dt);
  const double reuss = fundamental_bar_speed(std::vector<double>(N, 0.75), dt);
  const double c_series = fundamental_bar_speed(series, dt);
  const double c_parallel = fundamental_bar_speed(parallel, dt);
  const double c_random = fundamental_bar_speed(random, dt);
  std::printf("bar speeds [m/s]: Reuss %.1f, series %.1f, random %.1f, parallel %.1f, Voigt %.1f\n",
              reuss, c_series, c_random, c_parallel, voigt);
  EXPECT_LE(reuss, c_series);
  EXPECT_LT(c_series, c_random);
  EXPECT_LT(c_random, c_parallel);
  EXPECT_LE(c_parallel, voigt);
  EXPECT_NEAR(c_series, reuss, 0.05 * reuss);
  EXPECT_NEAR(c_parallel, voigt, 0.05 * voigt);
}

// The impact wave speed follows the P-wave modulus (paper geometry, Fig. 8, at 1 mm, 100 m/s):
// with G from the measured 5.33 km/s the state-based column is faster than the elastic-brittle
// bond-based one (nu = 1/4) by the ratio of the two lattice predictions sqrt(C11 / rho), within
// 3 %. The first-motion speed itself is the foot of a dispersive front (~11 % above each model's
// lattice speed at 1 mm), so each model is compared with its own lattice prediction. In a thin
// column (every node within delta of a face) the ratio is not this one: docs/peridynamics.md.
TEST(StateBased, ImpactWaveSpeedFollowsPWaveModulus) {
  auto run = [](BondModel m) {
    ImpactProblem p;
    p.bodies = {
        {"impactor", Material::steel_4340(), {-5e-3, 0, 0}, {5e-3, 20e-3, 20e-3}, {100., 0, 0}},
        {"column", Material::westerly_granite(), {0, 0, 0}, {40e-3, 20e-3, 20e-3}, {}}};
    p.options.spacing = 1e-3;
    p.options.bond_model = m;
    p.end_time = 9e-6;
    return run_impact(p);
  };
  const auto lps = run(BondModel::lps), bb = run(BondModel::elastic_brittle);
  ASSERT_TRUE(lps.fit.detected && bb.fit.detected);
  const double measured = lps.fit.speed / bb.fit.speed;
  const double predicted = lps.predicted_wave_speed / bb.predicted_wave_speed;
  EXPECT_GT(predicted, 1.05);
  EXPECT_NEAR(measured, predicted, 0.03 * predicted)
      << "lps " << lps.fit.speed << " (lattice " << lps.predicted_wave_speed << "), bond-based "
      << bb.fit.speed << " (lattice " << bb.predicted_wave_speed << ") m/s";
}

namespace {

// Independent code: LAMMPS's PERI package (Parks et al., PDLAMMPS: peri/lps with omega = 1/|xi|
// and the weighted volume over the reference family; peri/pmb; both with linear partial volumes
// and velocity Verlet) against ours on a free granite bar of 40 x 12 x 12 nodes, 1 mm spacing,
// horizon 3 h, whose first 4 layers start at 1 m/s (no failure, no contact: the strains stay
// ~1e-4). After 120 of our stable steps, returns the largest difference of any velocity
// component between the two codes [m/s] and the number of nodes past the bar's middle that
// move (> 1e-3 m/s). The codes can differ only in round-off and in LAMMPS's horizon, which must
// lie a little above 3 h to keep the |xi| = 3 h bonds (a relative 1e-12: it shifts LAMMPS's
// partial volumes by ~3e-12).
struct LammpsComparison {
  double largest_difference = 0., largest_speed = 0.;
  std::size_t moving_past_middle = 0;
};
LammpsComparison compare_with_lammps(BondModel model, InfluenceFunction influence) {
  const double h = 1e-3, pulse = 1., margin = 1e-12;
  const int nx = 40, ny = 12, nz = 12, steps = 120;
  Material g = Material::westerly_granite();
  g.critical_stretch = 1.;
  SolverOptions o = lps_options(h);
  o.bond_model = model;
  o.contact.enabled = false;
  o.influence_function = influence;
  System s({{"bar", g, {0, 0, 0}, {nx * h, ny * h, nz * h}, {}}}, o);
  s.finalize();
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.rx[i] < 4. * h) s.vx[i] = pulse;
  for (int n = 0; n < steps; ++n) s.step();

  // one folder per model and process: ctest runs the comparisons in parallel
  const auto dir = std::filesystem::temp_directory_path() /
                   ("periscale_lammps_" + to_string(model) + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  {
    std::ofstream in(dir / "bar.in");
    in.precision(17);
    in << "units si\nboundary s s s\natom_style peri\natom_modify map array\n"
       << "lattice sc " << h << " origin 0.5 0.5 0.5\n"
       << "region box block 0 " << nx << " 0 " << ny << " 0 " << nz << " units lattice\n"
       << "create_box 1 box\ncreate_atoms 1 box\n"
       << (model == BondModel::lps ? "pair_style peri/lps\npair_coeff 1 1 "
                                   : "pair_style peri/pmb\npair_coeff 1 1 ");
    if (model == BondModel::lps)
      in << g.bulk_modulus << " " << g.shear_modulus;
    else
      in << micromodulus(g.bulk_modulus, 3. * h); // c = 18 K / (pi delta^4), our delta
    in << " " << 3. * h * (1. + margin) << " 1.0 0.0\n"
       << "set group all density " << g.density << "\nset group all volume " << h * h * h << "\n"
       << "region pulse block INF 4 INF INF INF INF units lattice\n"
       << "group pulse region pulse\nvelocity pulse set " << pulse << " 0 0 units box\n"
       << "neighbor " << 0.1 * h << " bin\nfix 1 all nve\ntimestep " << s.dt() << "\n"
       << "thermo " << steps << "\nrun " << steps << "\n"
       << "write_dump all custom " << (dir / "bar.dump").string()
       << " x y z vx vy vz modify format float %.17g\n";
  }
  const std::string cmd = "cd '" + dir.string() +
                          "' && OMP_NUM_THREADS=1 lmp -log none -echo none " +
                          "-screen none -in bar.in";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  // Match the nodes by lattice index (displacements are ~1e-6 h).
  std::map<std::array<long, 3>, std::array<double, 3>> lammps;
  std::ifstream dump(dir / "bar.dump");
  std::string line;
  for (int k = 0; k < 9 && std::getline(dump, line); ++k) {
  } // header: timestep, number, box, column names
  while (std::getline(dump, line)) {
    std::istringstream r(line);
    double x, y, z, vx, vy, vz;
    if (!(r >> x >> y >> z >> vx >> vy >> vz)) continue;
    lammps[{std::lround(x / h - 0.5), std::lround(y / h - 0.5), std::lround(z / h - 0.5)}] = {
        vx, vy, vz};
  }
  EXPECT_EQ(lammps.size(), s.size());
  LammpsComparison out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const std::array<long, 3> key{std::lround(s.rx[i] / h - 0.5), std::lround(s.ry[i] / h - 0.5),
                                  std::lround(s.rz[i] / h - 0.5)};
    const auto it = lammps.find(key);
    if (it == lammps.end()) {
      ADD_FAILURE() << "node " << i << " has no LAMMPS atom";
      return {std::numeric_limits<double>::infinity(), 0., 0};
    }
    const std::array<double, 3> ours{s.vx[i], s.vy[i], s.vz[i]};
    for (int d = 0; d < 3; ++d)
      out.largest_difference = std::max(out.largest_difference, std::abs(ours[d] - it->second[d]));
    out.largest_speed = std::max(out.largest_speed, std::abs(s.vx[i]));
    if (s.rx[i] > 20. * h && std::abs(s.vx[i]) > 1e-3 * pulse) ++out.moving_past_middle;
  }
  std::printf("LAMMPS vs ours (%s): largest velocity difference %.3g m/s (max |vx| %.3g m/s, %zu "
              "moving nodes past the middle)\n",
              to_string(model).c_str(), out.largest_difference, out.largest_speed,
              out.moving_past_middle);
  std::filesystem::remove_all(dir);
  return out;
}

bool lammps_installed() {
  return std::system("command -v lmp >/dev/null 2>&1") == 0;
}

} // namespace

// peri/lps against our lps with omega = delta/|xi| (a constant factor in omega cancels through
// m). Measured: 5.3e-10 m/s of a 0.46 m/s peak; with omega = 1 on our side (another model) the
// difference is 0.41 m/s.
TEST(StateBased, MatchesLammpsPeriLpsNodeByNode) {
  if (!lammps_installed()) GTEST_SKIP() << "LAMMPS (lmp) not installed: install-deps.sh --test";
  const auto r = compare_with_lammps(BondModel::lps, InfluenceFunction::inverse_distance);
  EXPECT_GT(r.moving_past_middle, 100u) << "the pulse has not crossed the middle: vacuous check";
  EXPECT_LT(r.largest_difference, 1e-8) << "largest velocity difference to peri/lps [m/s]";
}

// The bond-based elastic-brittle model against peri/pmb, c = 18 K / (pi delta^4).
TEST(StateBased, BondBasedMatchesLammpsPeriPmbNodeByNode) {
  if (!lammps_installed()) GTEST_SKIP() << "LAMMPS (lmp) not installed: install-deps.sh --test";
  const auto r = compare_with_lammps(BondModel::elastic_brittle, InfluenceFunction::one);
  EXPECT_GT(r.moving_past_middle, 100u) << "the pulse has not crossed the middle: vacuous check";
  EXPECT_LT(r.largest_difference, 1e-8) << "largest velocity difference to peri/pmb [m/s]";
}

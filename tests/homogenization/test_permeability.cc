// Apparent permeability windows (paper Fig. 4b) against independent references:
//  - plane Poiseuille flow in a slit: k = h^3 / (12 H) per window height H (analytic; the
//    quadratic profile lies in the Q2 space, so the FE value is exact to round-off);
//  - a homogeneous Brinkman window of permeability kappa returns kappa under every condition;
//  - the periodic square array of cylinders against Sangani & Acrivos (1982) (published);
//  - the variational orderings behind the bounds: k^v <= k^per <= k^p per window, and the
//    sub-window (partition) inequalities of the upper and the lower bound;
//  - an enclosed pore carries no flow and leaves the solve regular; invalid inputs.
#include "periscale/core/errors.h"
#include "periscale/homogenization/bounds.h"
#include "periscale/homogenization/permeability.h"

#include "../expect_parameter.h"

#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <iostream>

using namespace periscale;
using namespace periscale::homogenization;
using FBC = FlowBoundaryCondition;

namespace {
// phase 0 pore fluid, phase 1 solid of permeability kappa_solid [m^2] (0: no-slip)
Microstructure blank_window(std::size_t nx, std::size_t ny, double pixel = 1.) {
  Microstructure m;
  m.dim = 2;
  m.n = {nx, ny, 1};
  m.pixel_size = pixel;
  m.phases = {Phase{}, Phase{}};
  m.phase.assign(m.size(), 0);
  return m;
}
FlowOptions flow(double kappa_solid, int e = 1) {
  FlowOptions o;
  o.phase_permeability = {INFINITY, kappa_solid};
  o.elements_per_pixel = e;
  return o;
}
// Sangani & Acrivos (1982), Int. J. Multiphase Flow 8, 193, eq. for the square array: drag
// per length F = 4 pi mu U / S(c), S = -ln(c)/2 - 0.738 + c - 0.887 c^2 + 2.038 c^3, U the
// mean (superficial) velocity. The pressure drop per period balances F over a cell of side l,
// so k = mu U l^2 / F = l^2 S(c) / (4 pi).
double sangani_acrivos_square(double c, double l) {
  const double S = -0.5 * std::log(c) - 0.738 + c - 0.887 * c * c + 2.038 * c * c * c;
  return l * l * S / (4. * M_PI);
}
Microstructure square_array_cell(std::size_t n, double radius) {
  auto m = blank_window(n, n);
  const double c0 = 0.5 * double(n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      const double x = double(i) + 0.5 - c0, y = double(j) + 0.5 - c0;
      if (x * x + y * y <= radius * radius) m.phase[m.index(i, j)] = 1;
    }
  return m;
}
} // namespace

TEST(Permeability, PoiseuilleSlitIsExact) {
  // rows 0-1 and 8-9 solid, 2..7 fluid: a slit of h = 6 pixels in a window of H = 10, flow
  // along x; per unit gradient and mu, v = y (h - y) / 2, <v> = h^3 / (12 H)
  for (int e : {1, 2}) {
    const double pixel = 1e-4; // [m]
    auto m = blank_window(12, 10, pixel);
    for (std::size_t i = 0; i < 12; ++i)
      for (std::size_t j : {0u, 1u, 8u, 9u}) m.phase[m.index(i, j)] = 1;
    const auto r = solve_permeability_window(m, flow(0., e), {FBC::pressure, FBC::periodic});
    const double exact = 6. * 6. * 6. / (12. * 10.) * pixel * pixel;
    for (auto bc : {FBC::pressure, FBC::periodic}) {
      const auto& k = r.get(bc).k;
      EXPECT_NEAR(k[0] / exact, 1., 1e-9) << to_string(bc) << " e=" << e;
      EXPECT_NEAR(k[1] / exact, 0., 1e-9) << to_string(bc); // mirror symmetry about the slit
      EXPECT_LT(r.get(bc).balance, 1e-8) << to_string(bc);  // power in = dissipation
    }
    // periodic: the solid rows close the window across y, so no mean flow along y
    EXPECT_NEAR(r.get(FBC::periodic).k[3] / exact, 0., 1e-9);
    EXPECT_NEAR(r.porosity, 0.6, 1e-15);
  }
}

TEST(Permeability, HomogeneousBrinkmanWindowGivesItsPermeability) {
  // uniform kappa: v = kappa f (pressure, periodic) and v = U with a linear pressure (velocity)
  // solve the Brinkman equations exactly in Q2/Q1
  const double pixel = 2e-5, kappa = 0.3 * pixel * pixel;
  auto m = blank_window(7, 5, pixel);
  std::fill(m.phase.begin(), m.phase.end(), 1);
  const auto r =
      solve_permeability_window(m, flow(kappa), {FBC::pressure, FBC::velocity, FBC::periodic});
  for (const auto& t : r.tensors) {
    EXPECT_NEAR(t.k[0] / kappa, 1., 1e-9) << to_string(t.bc);
    EXPECT_NEAR(t.k[3] / kappa, 1., 1e-9) << to_string(t.bc);
    EXPECT_NEAR(t.k[1] / kappa, 0., 1e-9) << to_string(t.bc);
    EXPECT_LT(t.balance, 1e-8) << to_string(t.bc);
  }
  // all pore fluid: nothing resists, every bound is +inf and nothing is solved
  auto fluid = blank_window(4, 4);
  const auto u = solve_permeability_window(fluid, flow(0.), {FBC::pressure});
  EXPECT_TRUE(u.unbounded);
  EXPECT_TRUE(std::isinf(u.get(FBC::pressure).k[0]));
}

TEST(Permeability, SquareArrayOfCylindersMatchesSanganiAcrivos) {
  // periodic cell with one no-slip pixel disk; the reference uses the disk's pixel area fraction
  // c. The staircase wall makes the error (measured, 1 and 2 Q2 cells per pixel alike:
  // c = 0.1: 4.9, 2.3, 1.5 % low at 32, 64, 128 px per cell; c = 0.2: 5.9, 4.5, 2.9 %); it must
  // fall as the resolution doubles.
  for (double c_target : {0.1, 0.2}) {
    std::vector<double> err;
    for (std::size_t n : {32u, 64u}) {
      const auto m = square_array_cell(n, double(n) * std::sqrt(c_target / M_PI));
      const double c = m.volume_fraction(1);
      const auto r = solve_permeability_window(m, flow(0., 1), {FBC::periodic});
      const auto& k = r.get(FBC::periodic).k;
      const double ref = sangani_acrivos_square(c, double(n));
      err.push_back(std::abs(k[0] / ref - 1.));
      std::cout << "[square array] c = " << c << ", cell " << n
                << " px: k11 / l^2 = " << k[0] / double(n * n) << ", Sangani-Acrivos "
                << ref / double(n * n) << ", rel. error " << err.back()
                << ", k22 / k11 - 1 = " << k[3] / k[0] - 1. << std::endl;
      EXPECT_NEAR(k[3] / k[0], 1., 1e-9); // the square symmetry of the cell
      EXPECT_NEAR(k[1] / k[0], 0., 1e-9);
    }
    EXPECT_LT(err[1], c_target < 0.15 ? 0.03 : 0.05) << "c = " << c_target;
    EXPECT_LT(err[1], err[0]) << "c = " << c_target;
  }
}

namespace {
Microstructure random_porous(std::size_t n, double solid_fraction, std::uint64_t seed) {
  Phase fluid, solid;
  return random_inclusions(2, n, 3.0, solid_fraction, fluid, solid, seed);
}
} // namespace

TEST(Permeability, BoundaryConditionOrderingPerWindow) {
  // nested admissible sets (velocity subset of periodic subset of pressure), hence
  // k^v <= k^per <= k^p in the Loewner order, window by window
  const double ks = 1e-2;
  for (std::uint64_t seed : {1u, 2u, 3u, 4u}) {
    const auto m = random_porous(24, 0.35, seed);
    const auto r =
        solve_permeability_window(m, flow(ks), {FBC::pressure, FBC::periodic, FBC::velocity});
    const auto &kp = r.get(FBC::pressure).k, &kper = r.get(FBC::periodic).k,
               &kv = r.get(FBC::velocity).k;
    EXPECT_TRUE(loewner_geq(kp, kper, 2, 1e-9)) << "seed " << seed;
    EXPECT_TRUE(loewner_geq(kper, kv, 2, 1e-9)) << "seed " << seed;
    EXPECT_TRUE(positive_definite(kv, 2));
    EXPECT_LT(r.get(FBC::velocity).balance, 1e-7);   // <v> = U (to the pressure regularization)
    EXPECT_LT(r.get(FBC::pressure).asymmetry, 1e-8); // reciprocity
    std::cout << "[ordering] seed " << seed << ": k11 pressure " << kp[0] << " periodic " << kper[0]
              << " velocity " << kv[0] << std::endl;
  }
}

TEST(Permeability, SubWindowInequalitiesOfBothBounds) {
  // Partition of a window into four quarters (the argument of eq. (21) for flow):
  //   upper: the big window's field restricted to a quarter is admissible there, so
  //          k^p(big) <= mean of the quarters' k^p;
  //   lower: the quarters' fields (v = U on every quarter boundary) glue into an admissible
  //          field of the big window, so R^v(big) <= mean of the quarters' R^v = (k^v)^-1.
  const double ks = 1e-2;
  for (std::uint64_t seed : {7u, 8u}) {
    const auto m = random_porous(32, 0.35, seed);
    const auto big = solve_permeability_window(m, flow(ks), {FBC::pressure, FBC::velocity});
    std::vector<double> kp(4, 0.), rv(4, 0.);
    for (std::size_t a : {0u, 16u})
      for (std::size_t b : {0u, 16u}) {
        const auto q = m.window({a, b, 0}, {16, 16, 1});
        const auto r = solve_permeability_window(q, flow(ks), {FBC::pressure, FBC::velocity});
        const auto R = invert(r.get(FBC::velocity).k, 2);
        for (int e = 0; e < 4; ++e) {
          kp[std::size_t(e)] += 0.25 * r.get(FBC::pressure).k[std::size_t(e)];
          rv[std::size_t(e)] += 0.25 * R[std::size_t(e)];
        }
      }
    EXPECT_TRUE(loewner_geq(kp, big.get(FBC::pressure).k, 2, 1e-9)) << "seed " << seed;
    EXPECT_TRUE(loewner_geq(rv, invert(big.get(FBC::velocity).k, 2), 2, 1e-9)) << "seed " << seed;
    std::cout << "[partition] seed " << seed << ": k^p big " << big.get(FBC::pressure).k[0]
              << " <= quarters " << kp[0] << "; k^v big " << big.get(FBC::velocity).k[0]
              << " >= 1 / mean R of quarters " << 1. / rv[0] << std::endl;
  }
}

TEST(Permeability, EnclosedPoreCarriesNoFlowAndKeepsTheSolveRegular) {
  // a straight open channel plus a closed pore in the no-slip solid: the pore's pressure level
  // is pinned, its fluid stays at rest, and k equals that of the channel alone
  auto m = blank_window(16, 12);
  std::fill(m.phase.begin(), m.phase.end(), 1);
  for (std::size_t i = 0; i < 16; ++i)
    for (std::size_t j = 2; j < 5; ++j) m.phase[m.index(i, j)] = 0; // channel
  auto channel_only = m;
  for (std::size_t i = 5; i < 10; ++i)
    for (std::size_t j = 7; j < 10; ++j) m.phase[m.index(i, j)] = 0; // closed pore
  m.phase[m.index(12, 9)] = 0; // and an isolated single-pixel pore
  for (auto bc : {FBC::pressure, FBC::periodic}) {
    const auto a = solve_permeability_window(m, flow(0.), {bc});
    const auto b = solve_permeability_window(channel_only, flow(0.), {bc});
    for (int e = 0; e < 4; ++e)
      EXPECT_NEAR(a.get(bc).k[std::size_t(e)], b.get(bc).k[std::size_t(e)], 1e-9 * b.get(bc).k[0])
          << to_string(bc) << " entry " << e;
    EXPECT_GT(b.get(bc).k[0], 0.);
  }
}

TEST(Permeability, PeriodicInclusionWindowsAreSamplesOfOneMedium) {
  // the windows of the flow and finite-strain studies: a periodic RSA box, the centre cut out.
  // Their mean solid fraction is the nominal p (4 standard errors, 300 boxes, fixed seeds), in
  // the centre as near the box's seam; the expected count of pixel centres in a disk is pi r^2.
  Phase a, b;
  std::vector<double> centre, seam;
  for (std::uint64_t s = 0; s < 300; ++s) {
    const auto m = random_inclusions(2, 36, 3., 0.3, a, b, 1000 + s, true);
    centre.push_back(m.window({9, 9, 0}, {18, 18, 1}).volume_fraction(1));
    seam.push_back(m.window({0, 0, 0}, {9, 36, 1}).volume_fraction(1));
  }
  for (const auto* x : {&centre, &seam}) {
    double mean = 0., var = 0.;
    for (double v : *x) mean += v / double(x->size());
    for (double v : *x) var += (v - mean) * (v - mean) / double(x->size() - 1);
    const double se = std::sqrt(var / double(x->size()));
    EXPECT_NEAR(mean, 0.3, 4. * se) << (x == &centre ? "centre" : "seam") << " se " << se;
  }
}

TEST(Permeability, InvalidInputsNameTheParameter) {
  auto m = random_porous(12, 0.3, 5);
  EXPECT_EQ(
      invalid_parameter_name([&] { solve_permeability_window(m, flow(0.), {FBC::velocity}); }),
      "permeability/solid_permeability");
  EXPECT_EQ(
      invalid_parameter_name([&] { solve_permeability_window(m, flow(-1.), {FBC::pressure}); }),
      "FlowOptions.phase_permeability");
  FlowOptions one;
  one.phase_permeability = {INFINITY};
  EXPECT_EQ(invalid_parameter_name([&] { solve_permeability_window(m, one, {FBC::pressure}); }),
            "FlowOptions.phase_permeability");
  EXPECT_EQ(
      invalid_parameter_name([&] { solve_permeability_window(m, flow(1e-2, 0), {FBC::pressure}); }),
      "window/elements_per_pixel");
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  MPI_Finalize();
  return rc;
}

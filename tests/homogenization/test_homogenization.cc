// Apparent properties of windows (paper Sec. 3, eqs. (18)-(21)) against exact references:
// a homogeneous window returns its own tensor under d, t and dt; a laminate aligned with the
// mesh gives exactly the harmonic / arithmetic means under the mixed (dt) condition; the
// hierarchy (S^t)^-1 <= C^dt <= C^d and Voigt/Reuss per window; the partition inequality of
// C^d and S^t; the 2D 50/50 checkerboard's exact sqrt(s1 s2) (Dykhne) between the ensemble
// bounds with the gap closing as delta grows; Hill-Mandel residuals at round-off; symmetry and
// positive definiteness; mesh convergence; direct and AMG solvers agree; invalid inputs.
#include "periscale/core/errors.h"
#include "periscale/homogenization/apparent.h"
#include "periscale/homogenization/bound_fields.h"
#include "periscale/homogenization/bounds.h"
#include "periscale/randomfields/statistics.h"

#include <gtest/gtest.h>
#include <mpi.h>
#include <omp.h>

#include <cmath>
#include <iostream>

using namespace periscale;
using namespace periscale::homogenization;
using BC = BoundaryCondition;

namespace {
Phase cond(double k) {
  Phase p;
  p.conductivity = k;
  p.bulk_modulus = k;
  p.shear_modulus = 0.6 * k;
  return p;
}
const std::vector<BC> all_bcs{BC::d, BC::t, BC::dt};
double max_rel_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double mx = 0., ref = 0.;
  for (std::size_t i = 0; i < a.size(); ++i) {
    mx = std::max(mx, std::abs(a[i] - b[i]));
    ref = std::max(ref, std::abs(b[i]));
  }
  return mx / ref;
}
} // namespace

TEST(Homogenization, HomogeneousWindowGivesItsOwnTensorUnderAllBCs) {
  for (int dim : {2, 3})
    for (Physics ph : {Physics::scalar, Physics::elasticity}) {
      const auto m = random_checkerboard(dim, 2, dim == 2 ? 4 : 2, 0.5, cond(3.), cond(3.), 1);
      WindowOptions o;
      o.physics = ph;
      const auto r = solve_window(m, o, all_bcs);
      const auto D = local_stiffness(m, 0, ph);
      for (const auto& t : r.tensors) {
        EXPECT_LT(max_rel_diff(t.C, D), 1e-9)
            << dim << "D " << to_string(ph) << " " << to_string(t.bc);
        for (double hm : t.hill_mandel) EXPECT_LT(std::abs(hm), 1e-9 * 3.);
      }
    }
}

// Layers normal to x: the exact effective conductivity is harmonic across and arithmetic along
// the layers; the mixed condition reproduces both exactly, d lies above and t below.
TEST(Homogenization, LaminateGivesExactHarmonicAndArithmeticMeansUnderMixedBC) {
  Microstructure m = random_checkerboard(2, 1, 8, 0., cond(1.), cond(10.), 1);
  for (std::size_t i = 0; i < 8; ++i)
    for (std::size_t j = 0; j < 8; ++j) m.phase[m.index(i, j)] = (i % 4) < 1 ? 1 : 0; // p = 1/4
  const double p = 0.25, harm = reuss_mean(1., 10., p), arith = voigt_mean(1., 10., p);
  WindowOptions o;
  const auto r = solve_window(m, o, all_bcs);
  const auto& dt = r.get(BC::dt);
  EXPECT_NEAR(dt.C[0], harm, 1e-10 * harm);
  EXPECT_NEAR(dt.C[3], arith, 1e-10 * arith);
  EXPECT_NEAR(dt.C[1], 0., 1e-10);
  EXPECT_GE(r.get(BC::d).C[0], harm * (1 + 1e-6));
  EXPECT_LE(1. / r.get(BC::t).S[3], arith * (1 - 1e-6));
}

// Per window: (S^t)^-1 <= C^dt <= C^d (Loewner order), all within Reuss <= . <= Voigt; symmetric
// and positive definite; Hill-Mandel residual of d and t at round-off.
TEST(Homogenization, HierarchyPerWindowAndVoigtReuss) {
  for (Physics ph : {Physics::scalar, Physics::elasticity}) {
    const auto m = random_checkerboard(2, 8, 4, 0.5, cond(1.), cond(10.), 42);
    WindowOptions o;
    o.physics = ph;
    const auto r = solve_window(m, o, all_bcs);
    const int nv = voigt_size(ph, 2);
    const auto Cd = r.get(BC::d).C, Ct = invert(r.get(BC::t).S, nv), Cdt = r.get(BC::dt).C;
    EXPECT_TRUE(loewner_geq(Cd, Cdt, nv, 1e-9)) << to_string(ph);
    EXPECT_TRUE(loewner_geq(Cdt, Ct, nv, 1e-9)) << to_string(ph);
    EXPECT_FALSE(loewner_geq(Ct, Cd, nv, 1e-9)) << "d and t coincide: the test has no teeth";
    for (const auto* C : {&Cd, &Ct}) {
      EXPECT_TRUE(symmetric(*C, nv, 1e-8));
      EXPECT_TRUE(positive_definite(*C, nv));
    }
    // Voigt: the volume average of the local tensors; Reuss: inverse of the average compliance
    std::vector<double> voigt(std::size_t(nv * nv), 0.), reuss_s(std::size_t(nv * nv), 0.);
    for (std::size_t px = 0; px < m.size(); ++px) {
      const auto D = local_stiffness(m, px, ph);
      const auto Sx = invert(D, nv);
      for (std::size_t e = 0; e < D.size(); ++e) {
        voigt[e] += D[e] / double(m.size());
        reuss_s[e] += Sx[e] / double(m.size());
      }
    }
    EXPECT_TRUE(loewner_geq(voigt, Cd, nv, 1e-9));
    EXPECT_TRUE(loewner_geq(Ct, invert(reuss_s, nv), nv, 1e-9));
    for (BC bc : {BC::d, BC::t, BC::dt}) // dt: the mixed identity <sigma.eps> = <sigma>.eps0
      for (double hm : r.get(bc).hill_mandel)
        EXPECT_LT(std::abs(hm), 1e-9 * (*std::max_element(Cd.begin(), Cd.end())));
  }
}

// C = sym(M) (apparent.h). Checked per window, 2D plane strain and 3D elasticity and the 2D
// scalar problem, contrast 10: C is exactly symmetric; under d and t, M itself is symmetric to
// the solver tolerance (reciprocity) and C's quadratic form gives each load case's energy
// <sigma . eps> (Hill-Mandel); under dt, C's diagonal is each load case's energy and the block
// of the normal loads, one linear problem, is symmetric before symmetrizing (reciprocity), while
// the cross-pattern skew part is real (the test fails if it were zero: nothing to symmetrize).
TEST(Homogenization, MixedTensorIsSymmetricAndCarriesTheLoadCaseEnergies) {
  for (int dim : {2, 3})
    for (Physics ph : {Physics::scalar, Physics::elasticity}) {
      if (dim == 3 && ph == Physics::scalar) continue;
      const auto m = dim == 2 ? random_checkerboard(2, 8, 2, 0.5, cond(1.), cond(10.), 5)
                              : random_checkerboard(3, 3, 2, 0.5, cond(1.), cond(10.), 5);
      WindowOptions o;
      o.physics = ph;
      o.solver = LinearSolver::direct;
      const auto r = solve_window(m, o, all_bcs);
      const int nv = voigt_size(ph, dim);
      const std::string what = std::to_string(dim) + "D " + to_string(ph) + " ";
      for (const auto& t : r.tensors) {
        for (int i = 0; i < nv; ++i)
          for (int j = 0; j < nv; ++j)
            EXPECT_EQ(t.C[std::size_t(i * nv + j)], t.C[std::size_t(j * nv + i)]);
        for (int k = 0; k < nv; ++k) {
          const double W = t.energy[std::size_t(k)];
          if (t.bc == BC::dt) {
            EXPECT_NEAR(t.C[std::size_t(k * nv + k)], W, 1e-10 * W) << what << "load " << k;
            continue;
          }
          double quad = 0.; // d: <eps>^T C <eps>; t: <sigma>^T S <sigma>
          const auto& x = t.bc == BC::d ? t.mean_strain : t.mean_stress;
          const auto& A = t.bc == BC::d ? t.C : t.S;
          for (int i = 0; i < nv; ++i)
            for (int j = 0; j < nv; ++j)
              quad += x[std::size_t(i * nv + k)] * A[std::size_t(i * nv + j)] *
                      x[std::size_t(j * nv + k)];
          EXPECT_NEAR(quad, W, 1e-9 * W) << what << to_string(t.bc) << " load " << k;
        }
        if (t.bc != BC::dt) {
          EXPECT_LT(t.asymmetry, 1e-9) << what << to_string(t.bc);
        }
      }
      const auto& dt = r.get(BC::dt);
      if (ph == Physics::elasticity) { // the normal loads' block: one linear problem
        for (int i = 0; i < dim; ++i)
          for (int j = 0; j < dim; ++j) {
            EXPECT_NEAR(dt.mean_stress[std::size_t(i * nv + j)],
                        dt.mean_stress[std::size_t(j * nv + i)], 1e-10 * dt.C[0])
                << what << i << j;
          }
      }
      std::cout << what << "dt: skew part of M = " << dt.asymmetry << " x max diagonal\n";
      EXPECT_GT(dt.asymmetry, 1e-6) << what << "M symmetric: the test shows nothing";
    }
}

// N-phase scalar Hashin-Shtrikman against the two-phase closed form (a different formula:
// k_ref + p_o / (1/(k_o - k_ref) + p_ref/(d k_ref))), inside Voigt/Reuss, equal phases exact, a
// phase of zero fraction ignored.
// The isotropic projections G^d (of C) and G^t (of S) are, for a cubic crystal, Hill's (1952)
// Voigt and Reuss averages G_V = (C11 - C12 + 3 C44) / 5 and G_R = 5 / (4 (S11 - S12) + 3 S44)
// (published closed forms), and exact for an isotropic tensor (3D and 2D plane strain).
TEST(Homogenization, ShearProjectionsAreHillsVoigtAndReussAverages) {
  const double c11 = 107.3, c12 = 60.9, c44 = 28.3; // aluminium-like cubic constants [GPa]
  std::vector<double> C(36, 0.), S(36, 0.);
  const double den = (c11 - c12) * (c11 + 2. * c12);
  const double s11 = (c11 + c12) / den, s12 = -c12 / den, s44 = 1. / c44;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      C[std::size_t(i * 6 + j)] = i == j ? c11 : c12;
      S[std::size_t(i * 6 + j)] = i == j ? s11 : s12;
    }
  for (int i = 3; i < 6; ++i) C[std::size_t(i * 7)] = c44, S[std::size_t(i * 7)] = s44;
  EXPECT_NEAR(shear_modulus_d(C, 3), (c11 - c12 + 3. * c44) / 5., 1e-12);
  EXPECT_NEAR(shear_modulus_t(S, 3), 5. / (4. * (s11 - s12) + 3. * s44), 1e-12);
  EXPECT_LT(shear_modulus_t(S, 3), shear_modulus_d(C, 3));
  EXPECT_NEAR(dilatational_modulus(C, Physics::elasticity, 3), (c11 + 2. * c12) / 3., 1e-12);
  // isotropic, 2D plane strain: C11 = lambda + 2G, C12 = lambda, C33 = G (Voigt 3x3)
  const double lambda = 40., G = 25.;
  std::vector<double> C2{lambda + 2 * G, lambda, 0., lambda, lambda + 2 * G, 0., 0., 0., G};
  const double e = 1. / ((lambda + 2 * G) * (lambda + 2 * G) - lambda * lambda);
  std::vector<double> S2{
      (lambda + 2 * G) * e, -lambda * e, 0., -lambda * e, (lambda + 2 * G) * e, 0., 0., 0., 1. / G};
  EXPECT_NEAR(shear_modulus_d(C2, 2), G, 1e-12);
  EXPECT_NEAR(shear_modulus_t(S2, 2), G, 1e-12);
}

TEST(Homogenization, MultiphaseScalarHashinShtrikman) {
  for (int dim : {2, 3})
    for (double p : {0.1, 0.5, 0.8}) {
      const auto two = hashin_shtrikman(1., 10., p, dim);
      const auto n = hashin_shtrikman(std::vector<double>{1., 10.}, {1. - p, p}, dim);
      EXPECT_NEAR(n.first, two.first, 1e-13 * two.second);
      EXPECT_NEAR(n.second, two.second, 1e-13 * two.second);
      const auto z = hashin_shtrikman(std::vector<double>{1., 10., 1e6}, {1. - p, p, 0.}, dim);
      EXPECT_NEAR(z.second, two.second, 1e-13 * two.second);
    }
  const std::vector<double> k{1., 4., 20.}, c{0.3, 0.5, 0.2};
  const auto [lo, hi] = hashin_shtrikman(k, c, 3);
  double voigt = 0., reuss = 0.;
  for (int i = 0; i < 3; ++i) {
    voigt += c[i] * k[i];
    reuss += c[i] / k[i];
  }
  EXPECT_LT(1. / reuss, lo);
  EXPECT_LT(lo, hi);
  EXPECT_LT(hi, voigt);
  const auto same = hashin_shtrikman(std::vector<double>{3., 3., 3.}, c, 2);
  EXPECT_NEAR(same.first, 3., 1e-14);
  EXPECT_NEAR(same.second, 3., 1e-14);
}

// WindowFamily (mesh, DoFs and constraints reused; small windows by dense Cholesky of the
// reduced system) against solve_window (everything per window, UMFPACK): the same tensors to
// 1e-12 relative, every BC, 2D/3D, scalar/elasticity, isotropic phases and rotated cubic grains,
// windows of one family solved in turn (materials really change); a window above the dense
// limit falls back to UMFPACK and then agrees bit for bit; another shape is refused.
TEST(Homogenization, WindowFamilyMatchesSolveWindow) {
  for (int dim : {2, 3})
    for (Physics ph : {Physics::scalar, Physics::elasticity}) {
      WindowOptions o;
      o.physics = ph;
      std::vector<Microstructure> ms;
      for (std::uint64_t seed = 1; seed <= 3; ++seed)
        ms.push_back(random_checkerboard(dim, 2, dim == 2 ? 4 : 2, 0.5, cond(1.), cond(10.), seed));
      ms.push_back(voronoi_polycrystal(dim, dim == 2 ? 8 : 4, 3, Phase::tantalum(), 9));
      WindowFamily fam(ms.front(), o);
      for (const auto& m : ms) {
        const auto ref = solve_window(m, o, all_bcs);
        const auto got = fam.solve(m, all_bcs);
        ASSERT_EQ(got.dofs, ref.dofs);
        for (std::size_t b = 0; b < all_bcs.size(); ++b) {
          EXPECT_LT(max_rel_diff(got.tensors[b].C, ref.tensors[b].C), 1e-12)
              << dim << "D " << to_string(ph) << " " << to_string(all_bcs[b]);
          EXPECT_LT(max_rel_diff(got.tensors[b].S, ref.tensors[b].S), 1e-12);
        }
        EXPECT_EQ(got.density, ref.density);
      }
    }
  // 2D elasticity 32^2 pixels: 2178 dofs, > 1500 free under t: UMFPACK, as solve_window
  const auto big = random_checkerboard(2, 8, 4, 0.5, cond(1.), cond(10.), 4);
  WindowOptions o;
  o.physics = Physics::elasticity;
  WindowFamily fam(big, o);
  const auto ref = solve_window(big, o, {BC::t});
  EXPECT_EQ(fam.solve(big, {BC::t}).get(BC::t).C, ref.get(BC::t).C);
  EXPECT_THROW(fam.solve(random_checkerboard(2, 4, 4, 0.5, cond(1.), cond(10.), 4), {BC::t}),
               std::logic_error);
}

// Partition inequality (Huet 1990): C^d of a window <= mean of C^d over its aligned
// sub-windows, and S^t likewise, exactly, per realization.
TEST(Homogenization, PartitionInequalityPerRealization) {
  const auto m = random_checkerboard(2, 8, 2, 0.5, cond(1.), cond(10.), 7);
  WindowOptions o;
  const auto big = solve_window(m, o, {BC::d, BC::t});
  std::vector<double> mean_cd(4, 0.), mean_st(4, 0.);
  for (std::size_t a = 0; a < 2; ++a)
    for (std::size_t b = 0; b < 2; ++b) {
      const auto sub = solve_window(m.window({a * 8, b * 8, 0}, {8, 8, 1}), o, {BC::d, BC::t});
      for (int e = 0; e < 4; ++e) {
        mean_cd[e] += sub.get(BC::d).C[e] / 4.;
        mean_st[e] += sub.get(BC::t).S[e] / 4.;
      }
    }
  EXPECT_TRUE(loewner_geq(mean_cd, big.get(BC::d).C, 2, 1e-10));
  EXPECT_TRUE(loewner_geq(mean_st, big.get(BC::t).S, 2, 1e-10));
}

// 2D 50/50 random checkerboard: effective conductivity sqrt(k1 k2) exactly (Keller/Dykhne).
// Ensemble of 12 windows at delta = 2 and 8: <S^t>^-1 < sqrt(10) < <C^d>, and the relative gap
// between the bounds shrinks with delta. Both hold far beyond the ensembles' standard errors
// at these sizes (checked: gap >> 4 s.e.).
TEST(Homogenization, CheckerboardExactValueBetweenBoundsWhichCloseIn) {
  const double exact = std::sqrt(10.);
  double gap_prev = INFINITY;
  for (std::size_t delta : {2u, 8u}) {
    double cd = 0., st = 0.;
    const int N = 12;
    for (int r = 0; r < N; ++r) {
      const auto m = random_checkerboard(2, delta, 4, 0.5, cond(1.), cond(10.), 100 + r);
      const auto w = solve_window(m, {}, {BC::d, BC::t});
      cd += 0.5 * (w.get(BC::d).C[0] + w.get(BC::d).C[3]) / N;
      st += 0.5 * (w.get(BC::t).S[0] + w.get(BC::t).S[3]) / N;
    }
    EXPECT_GT(cd, exact) << "delta " << delta;
    EXPECT_LT(1. / st, exact) << "delta " << delta;
    const double gap = (cd - 1. / st) / exact;
    EXPECT_LT(gap, gap_prev);
    gap_prev = gap;
  }
  const auto [lo, hi] = hashin_shtrikman(1., 10., 0.5, 2);
  EXPECT_LT(lo, exact);
  EXPECT_GT(hi, exact);
  EXPECT_NEAR(lo, 1. + 0.5 / (1. / 9. + 0.5 / 2.), 1e-12); // Maxwell-Garnett form
}

TEST(Homogenization, MeshRefinementConvergesAndSolversAgree) {
  const auto m = random_checkerboard(2, 4, 1, 0.5, cond(1.), cond(10.), 3);
  std::vector<double> c;
  for (int e : {1, 2, 4, 8}) {
    WindowOptions o;
    o.elements_per_pixel = e;
    c.push_back(solve_window(m, o, {BC::d}).get(BC::d).C[0]);
  }
  EXPECT_GT(std::abs(c[0] - c[3]), std::abs(c[1] - c[3]));
  EXPECT_GT(std::abs(c[1] - c[3]), std::abs(c[2] - c[3]));
  for (Physics ph : {Physics::scalar, Physics::elasticity}) {
    WindowOptions a, b;
    a.physics = b.physics = ph;
    a.elements_per_pixel = b.elements_per_pixel = 4;
    a.solver = LinearSolver::direct;
    b.solver = LinearSolver::cg_amg;
    b.relative_tolerance = 1e-12;
    const auto ra = solve_window(m, a, all_bcs), rb = solve_window(m, b, all_bcs);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_LT(max_rel_diff(rb.tensors[k].C, ra.tensors[k].C), 1e-7) << to_string(ph) << k;
      EXPECT_GT(rb.tensors[k].iterations[0], 0u);
    }
  }
}

TEST(Homogenization, ThreeDimensionalElasticityOrdering) {
  const auto m = random_checkerboard(3, 3, 2, 0.5, cond(1.), cond(10.), 5);
  WindowOptions o;
  o.physics = Physics::elasticity;
  const auto r = solve_window(m, o, all_bcs);
  const auto Cd = r.get(BC::d).C, Ct = invert(r.get(BC::t).S, 6), Cdt = r.get(BC::dt).C;
  EXPECT_TRUE(loewner_geq(Cd, Cdt, 6, 1e-9));
  EXPECT_TRUE(loewner_geq(Cdt, Ct, 6, 1e-9));
  EXPECT_GE(dilatational_modulus(Cd, o.physics, 3), 1. / (1. / 1. * 0.5 + 0.5 / 10.));
  EXPECT_LE(pressure_modulus(r.get(BC::t).S, o.physics, 3), dilatational_modulus(Cd, o.physics, 3));
}

// Cubic grains: a single grain, any orientation, keeps the rotation invariants (bulk modulus
// (c11 + 2 c12)/3 under d and t alike).
TEST(Homogenization, RotatedCubicGrainKeepsBulkModulus) {
  auto m = voronoi_polycrystal(3, 2, 1, Phase::tantalum(), 9);
  WindowOptions o;
  o.physics = Physics::elasticity;
  const auto r = solve_window(m, o, {BC::d, BC::t});
  const double K = (266e9 + 2 * 158e9) / 3.;
  EXPECT_NEAR(dilatational_modulus(r.get(BC::d).C, o.physics, 3), K, 1e-9 * K);
  EXPECT_NEAR(pressure_modulus(r.get(BC::t).S, o.physics, 3), K, 1e-9 * K);
}

TEST(Homogenization, InvalidInputsNameTheParameter) {
  auto m = random_checkerboard(2, 2, 2, 0.5, cond(-1.), cond(10.), 1);
  try {
    solve_window(m, {}, {BC::d});
    FAIL() << "accepted a negative conductivity";
  } catch (const InvalidParameter& e) {
    EXPECT_NE(std::string(e.what()).find("phase_0/conductivity"), std::string::npos) << e.what();
  }
  const auto ok = random_checkerboard(2, 2, 2, 0.5, cond(1.), cond(10.), 1);
  EXPECT_THROW(ok.window({2, 0, 0}, {4, 4, 1}), InvalidParameter);
  EXPECT_THROW(random_checkerboard(2, 2, 0, 0.5, cond(1.), cond(2.), 1), InvalidParameter);
}

// Bound fields over a tiled granite-like 3D microstructure: per window K^t <= K^d (the bound
// property of each window), density equals the exact voxel average of the window, and a
// homogeneous microstructure gives K^d = K^t = K to round-off; a window smaller than a grain
// is refused.
TEST(Homogenization, BoundFieldsBracketAndAverageDensityExactly) {
  const auto ph = granite_minerals();
  const auto m = random_multiphase_checkerboard(3, {4, 2, 2}, 2, granite_fractions(), ph, 3);
  WindowOptions o;
  o.physics = Physics::elasticity;
  const auto f = bound_fields(m, 4, 4, o, {BC::d, BC::t});
  ASSERT_EQ(f.size(), 2u * 1u * 1u);
  for (std::size_t w = 0; w < f.size(); ++w) {
    EXPECT_LE(f.K_t[w], f.K_d[w] * (1 + 1e-12)) << "window " << w;
    EXPECT_LT(f.K_t[w], f.K_d[w]) << "heterogeneous window: bounds should differ";
    const auto win = m.window({w * 4, 0, 0}, {4, 4, 4});
    double rho = 0.;
    for (auto p : win.phase) rho += ph[std::size_t(p)].density;
    EXPECT_NEAR(f.density[w], rho / 64., 1e-12 * rho / 64.);
  }
  const auto hom = random_multiphase_checkerboard(3, {2, 2, 2}, 2, {1., 0., 0., 0.}, ph, 3);
  const auto fh = bound_fields(hom, 2, 2, o, {BC::d, BC::t});
  for (std::size_t w = 0; w < fh.size(); ++w) {
    EXPECT_NEAR(fh.K_d[w], ph[0].bulk_modulus, 1e-9 * ph[0].bulk_modulus);
    EXPECT_NEAR(fh.K_t[w], ph[0].bulk_modulus, 1e-9 * ph[0].bulk_modulus);
  }
  EXPECT_THROW(bound_fields(m, 1, 1, o, {BC::d}), InvalidParameter); // grain = 2 voxels
}

// Elastic Hashin-Shtrikman bounds (Walpole form) against exact references: a single phase
// gives its own moduli (2D: the plane-strain kappa = K + G/3); equal shear moduli make the bulk
// bounds coincide with Hill's (1963) exact effective modulus, which the window solver
// reproduces for a laminate; the bounds lie inside Voigt and Reuss; checkerboard ensembles
// fall inside them.
TEST(Homogenization, ElasticHashinShtrikmanBounds) {
  const auto one = hashin_shtrikman_elastic({5.}, {2.}, {1.}, 3);
  EXPECT_NEAR(one.bulk_lower, 5., 1e-12);
  EXPECT_NEAR(one.shear_upper, 2., 1e-12);
  const auto one2 = hashin_shtrikman_elastic({5.}, {3.}, {1.}, 2);
  EXPECT_NEAR(one2.bulk_upper, 6., 1e-12);
  for (int dim : {2, 3}) {
    const double G = 0.6, a = 2. * (dim - 1.) / dim;
    const double k0 = dim == 3 ? 1. : 1. + G / 3., k1 = dim == 3 ? 10. : 10. + G / 3.;
    const double hill = 1. / (0.3 / (k0 + a * G) + 0.7 / (k1 + a * G)) - a * G;
    const auto b = hashin_shtrikman_elastic({1., 10.}, {G, G}, {0.3, 0.7}, dim);
    EXPECT_NEAR(b.bulk_lower, hill, 1e-12 * hill);
    EXPECT_NEAR(b.bulk_upper, hill, 1e-12 * hill);
    EXPECT_NEAR(b.shear_lower, G, 1e-12);
    const auto c = hashin_shtrikman_elastic({1., 10.}, {0.6, 6.}, {0.5, 0.5}, dim);
    EXPECT_LT(c.bulk_lower, c.bulk_upper);
    EXPECT_LT(c.shear_lower, c.shear_upper);
    EXPECT_GT(c.bulk_lower, reuss_mean(k0, dim == 3 ? 10. : 12., 0.5));
    EXPECT_LT(c.bulk_upper, voigt_mean(k0, dim == 3 ? 10. : 12., 0.5));
    EXPECT_GT(c.shear_lower, reuss_mean(0.6, 6., 0.5));
    EXPECT_LT(c.shear_upper, voigt_mean(0.6, 6., 0.5));
  }
  // Hill's theorem in the solver: a plane-strain laminate of phases with equal shear moduli
  // under the mixed condition (exact for laminates) has the pure-pressure modulus kappa* that
  // the coinciding bounds give, to round-off; d lies above, t below.
  Phase soft, stiff;
  soft.bulk_modulus = 1.;
  stiff.bulk_modulus = 10.;
  soft.shear_modulus = stiff.shear_modulus = 0.6;
  Microstructure lam = random_checkerboard(2, 1, 8, 0., soft, stiff, 1);
  for (std::size_t x = 0; x < 8; ++x)
    for (std::size_t y = 0; y < 8; ++y) lam.phase[lam.index(x, y)] = x < 4 ? 1 : 0;
  WindowOptions o;
  o.physics = Physics::elasticity;
  const double hill = hashin_shtrikman_elastic({1., 10.}, {0.6, 0.6}, {0.5, 0.5}, 2).bulk_lower;
  const auto r = solve_window(lam, o, all_bcs);
  EXPECT_NEAR(pressure_modulus(r.get(BC::dt).S, Physics::elasticity, 2), hill, 1e-9 * hill);
  EXPECT_GT(dilatational_modulus(r.get(BC::d).C, Physics::elasticity, 2), hill * (1 + 1e-3));
  EXPECT_LT(pressure_modulus(r.get(BC::t).S, Physics::elasticity, 2), hill * (1 - 1e-3));
  // Random 2D checkerboards, contrast 10 in K and G: the ensemble means of K^d and K^t (delta
  // 8, 12 windows) lie inside the Hashin-Shtrikman bulk bounds, each by more than 3 standard
  // errors. (Not Hill's value for equal shear moduli: 2 elements per grain leave the corner
  // singularities under-resolved, and the FE response is a few per cent stiff there.)
  Phase s1 = soft, s2 = stiff;
  s2.shear_modulus = 6.;
  const auto hs = hashin_shtrikman_elastic({1., 10.}, {0.6, 6.}, {0.5, 0.5}, 2);
  std::vector<double> kd, kt;
  for (unsigned s = 0; s < 12; ++s) {
    const auto w =
        solve_window(random_checkerboard(2, 8, 2, 0.5, s1, s2, 100 + s), o, {BC::d, BC::t});
    kd.push_back(dilatational_modulus(w.get(BC::d).C, Physics::elasticity, 2));
    kt.push_back(pressure_modulus(w.get(BC::t).S, Physics::elasticity, 2));
  }
  const auto sd = randomfields::summarize(kd), st = randomfields::summarize(kt);
  EXPECT_GT(sd.mean - 3. * sd.sd / std::sqrt(12.), hs.bulk_lower) << sd.mean;
  EXPECT_LT(st.mean + 3. * st.sd / std::sqrt(12.), hs.bulk_upper) << st.mean;
  EXPECT_LT(st.mean, sd.mean);
}

// The traction problem held by a minimal pin (direct solver) and the floating one (rigid modes
// projected out, CG + AMG with rotations in the near-null space) are the same boundary-value
// problem: their apparent tensors agree to the CG tolerance, in 3D elasticity where the rigid
// modes include three rotations.
TEST(Homogenization, FloatingTractionSolveMatchesPinnedDirect) {
  const auto m = random_checkerboard(3, 3, 2, 0.5, cond(1.), cond(10.), 8);
  WindowOptions a, b, c;
  a.physics = b.physics = c.physics = Physics::elasticity;
  a.solver = LinearSolver::direct;
  b.solver = c.solver = LinearSolver::cg_amg;
  b.relative_tolerance = c.relative_tolerance = 1e-12;
  c.floating_traction = false; // pinned, iterative
  const auto ra = solve_window(m, a, {BC::t}), rb = solve_window(m, b, {BC::t}),
             rc = solve_window(m, c, {BC::t});
  EXPECT_LT(max_rel_diff(rb.get(BC::t).S, ra.get(BC::t).S), 1e-7);
  EXPECT_LT(max_rel_diff(rc.get(BC::t).S, ra.get(BC::t).S), 1e-7);
  for (double hm : rb.get(BC::t).hill_mandel) EXPECT_LT(std::abs(hm), 1e-8);
}

// One window solved by all ranks of MPI_COMM_WORLD on a p4est triangulation (ctest runs this
// with 1 and with 2 ranks) gives the serial direct solver's tensors to the CG tolerance, for
// every BC, in 2D scalar and 3D elasticity, and the same answer on every rank.
TEST(Homogenization, DistributedWindowMatchesSerial) {
  for (int dim : {2, 3}) {
    const Physics ph = dim == 2 ? Physics::scalar : Physics::elasticity;
    const auto m = random_checkerboard(dim, dim == 2 ? 8 : 3, 4, 0.5, cond(1.), cond(10.), 9);
    WindowOptions serial, dist;
    serial.physics = dist.physics = ph;
    serial.solver = LinearSolver::direct;
    dist.relative_tolerance = 1e-12;
    const auto rs = solve_window(m, serial, all_bcs);
    const auto rd = solve_window_distributed(m, dist, all_bcs, MPI_COMM_WORLD);
    EXPECT_EQ(rd.dofs, rs.dofs);
    EXPECT_EQ(rd.cells, rs.cells);
    for (std::size_t k = 0; k < all_bcs.size(); ++k) {
      EXPECT_LT(max_rel_diff(rd.tensors[k].C, rs.tensors[k].C), 1e-7) << dim << " " << k;
      EXPECT_GT(rd.tensors[k].iterations[0], 0u);
      for (double hm : rd.tensors[k].hill_mandel) EXPECT_LT(std::abs(hm), 1e-8);
      std::vector<double> c0 = rd.tensors[k].C; // rank 0's tensor on every rank
      MPI_Bcast(c0.data(), int(c0.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD);
      EXPECT_EQ(c0, rd.tensors[k].C);
    }
  }
  WindowOptions direct;
  direct.solver = LinearSolver::direct;
  EXPECT_THROW(solve_window_distributed(random_checkerboard(2, 2, 2, 0.5, cond(1.), cond(2.), 1),
                                        direct, {BC::d}, MPI_COMM_WORLD),
               InvalidParameter);
}

// ML's set-up is not thread-safe (a global in ml_qr_fix.cpp); the solver serializes it. Large
// windows solve their BC types on concurrent threads, each with its own ML hierarchy: repeated
// threaded solves must not crash and must agree with the one-thread solve. CG + AMG results
// are not bit-identical across thread counts (Epetra's threaded reductions sum in another
// order); they agree to the CG tolerance: the documented bound is 1e3 x relative_tolerance.
TEST(Homogenization, ThreadedAmgSetupIsSafeAndAgreesWithOneThreadWithinTolerance) {
  const auto m = random_checkerboard(2, 40, 4, 0.5, cond(1.), cond(10.), 7); // 160^2 pixels
  for (Physics ph : {Physics::scalar, Physics::elasticity}) {
    WindowOptions o;
    o.physics = ph;
    o.solver = LinearSolver::cg_amg;
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const auto ref = solve_window(m, o, all_bcs);
    ASSERT_GT(ref.dofs, 20000u); // large enough for concurrent BC solves
    omp_set_num_threads(std::max(3, threads));
    for (int rep = 0; rep < 4; ++rep) {
      const auto r = solve_window(m, o, all_bcs);
      for (std::size_t k = 0; k < all_bcs.size(); ++k)
        EXPECT_LT(max_rel_diff(r.tensors[k].C, ref.tensors[k].C), 1e3 * o.relative_tolerance)
            << to_string(ph) << " " << to_string(all_bcs[k]);
    }
    omp_set_num_threads(threads);
  }
}

// Bound-field windows run on OpenMP threads (issue 12): each window is one independent solve
// on one thread, so the fields must equal the one-thread fields bit for bit, with the direct
// solver and with CG + AMG. Repeated to give an intermittent crash a chance to show: before
// the fix in window_threads.h (SelfCommunicator, comm_self_mutex), threads built Trilinos
// objects on one MPI_COMM_SELF at once and crashed in Epetra_MpiComm::MinAll (this test: 1 of
// 50 runs, and again 1 in 8 x 5 repetitions with only the explicit matrices moved off it).
class BoundFieldsOnThreads : public ::testing::TestWithParam<LinearSolver> {};
TEST_P(BoundFieldsOnThreads, EqualOneThreadBitForBit) {
  const auto ph = granite_minerals();
  const auto m = random_multiphase_checkerboard(3, {6, 3, 3}, 2, granite_fractions(), ph, 5);
  {
    const LinearSolver solver = GetParam();
    WindowOptions o;
    o.physics = Physics::elasticity;
    o.solver = solver;
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const auto ref = bound_fields(m, 4, 2, o, {BC::d, BC::t});
    ASSERT_EQ(ref.size(), 5u * 2u * 2u);
    omp_set_num_threads(std::max(3, threads));
    for (int rep = 0; rep < 3; ++rep) {
      const auto f = bound_fields(m, 4, 2, o, {BC::d, BC::t});
      for (std::size_t w = 0; w < f.size(); ++w) {
        EXPECT_EQ(f.K_d[w], ref.K_d[w]) << to_string(solver) << " window " << w;
        EXPECT_EQ(f.K_t[w], ref.K_t[w]) << to_string(solver) << " window " << w;
        EXPECT_EQ(f.G_d[w], ref.G_d[w]) << to_string(solver) << " window " << w;
        EXPECT_EQ(f.G_t[w], ref.G_t[w]) << to_string(solver) << " window " << w;
      }
      for (std::size_t b = 0; b < f.C.size(); ++b) EXPECT_EQ(f.C[b], ref.C[b]);
    }
    omp_set_num_threads(threads);
  }
}
INSTANTIATE_TEST_SUITE_P(Homogenization, BoundFieldsOnThreads,
                         ::testing::Values(LinearSolver::direct, LinearSolver::cg_amg),
                         [](const auto& info) { return to_string(info.param); });

int main(int argc, char** argv) {
  int provided = 0; // MULTIPLE: concurrent window solves call MPI inside deal.II/Trilinos
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided); // Trilinos (AMG) needs MPI
  ::testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  MPI_Finalize();
  return rc;
}

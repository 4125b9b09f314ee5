// Finite-elasticity windows (paper Fig. 4c) against independent references:
//  - a homogeneous window under uniaxial stress: the closed-form neo-Hookean response (lateral
//    stretch from P_22 = 0 solved here by Newton on the scalar equation), every condition;
//  - a laminate stretched along its layers under the mixed condition: each layer in its own
//    uniaxial stress state, <P_11> = sum c_i P_11,i (exact);
//  - the consistent tangent against central differences of the residual;
//  - per window the energy ordering W^d >= W^dt >= W^t of nested admissible sets and the
//    finite-strain Hill-Mandel condition <P : dF> = Pbar : d<F> at every load step;
//  - the small-stretch limit against the linear window solver (C^d, S^t, verified elsewhere
//    against an independent FEM solve).
#include "periscale/core/errors.h"
#include "periscale/homogenization/apparent.h"
#include "periscale/homogenization/bounds.h"
#include "periscale/homogenization/finite_strain.h"

#include "../expect_parameter.h"

#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <iostream>

using namespace periscale;
using namespace periscale::homogenization;
using BC = BoundaryCondition;

namespace {
Phase solid(double G, double K) {
  Phase p;
  p.shear_modulus = G;
  p.bulk_modulus = K;
  p.conductivity = K;
  return p;
}
// closed form: plane-strain neo-Hookean under F = diag(lam, l2), P_22 = 0
struct Uniaxial {
  double l2, P11, W;
};
Uniaxial uniaxial(double lam, const Phase& ph) {
  const double G = ph.shear_modulus, L = ph.bulk_modulus - 2. * G / 3.;
  double l2 = 1.;
  for (int it = 0; it < 100; ++it) { // P22(l2) = G (l2 - 1/l2) + L ln(lam l2) / l2
    const double f = G * (l2 - 1. / l2) + L * std::log(lam * l2) / l2;
    const double df = G * (1. + 1. / (l2 * l2)) + L * (1. - std::log(lam * l2)) / (l2 * l2);
    l2 -= f / df;
  }
  const double lnJ = std::log(lam * l2);
  return {l2, G * (lam - 1. / lam) + L * lnJ / lam,
          0.5 * G * (lam * lam + l2 * l2 + 1. - 3. - 2. * lnJ) + 0.5 * L * lnJ * lnJ};
}
Microstructure window(std::size_t nx, std::size_t ny, std::vector<Phase> phases) {
  Microstructure m;
  m.dim = 2;
  m.n = {nx, ny, 1};
  m.phases = std::move(phases);
  m.phase.assign(m.size(), 0);
  return m;
}
const std::vector<BC> all_bcs{BC::d, BC::dt, BC::t};
} // namespace

TEST(FiniteStrain, HomogeneousWindowIsTheClosedFormResponse) {
  const Phase ph = solid(1e9, 2.5e9);
  const auto m = window(6, 5, {ph});
  for (double lmax : {1.3, 0.8}) {
    FiniteStrainOptions o;
    o.max_stretch = lmax;
    o.load_steps = 3;
    const auto r = solve_finite_strain_window(m, o, all_bcs);
    for (const auto& s : r.responses)
      for (std::size_t k = 1; k < s.stretch.size(); ++k) {
        const auto ex = uniaxial(s.stretch[k], ph);
        EXPECT_NEAR(s.nominal_stress[k] / ex.P11, 1., 1e-8) << to_string(s.bc) << " k=" << k;
        EXPECT_NEAR(s.lateral_stretch[k], ex.l2, 1e-10) << to_string(s.bc);
        EXPECT_NEAR(s.energy[k] / ex.W, 1., 1e-8) << to_string(s.bc);
      }
  }
}

TEST(FiniteStrain, LaminateAlongTheLayersIsExactUnderTheMixedCondition) {
  // rows (layers normal to y) of two phases, 3 : 2; each layer is in uniaxial stress along x
  const Phase a = solid(1e9, 2.5e9), b = solid(8e9, 12e9);
  auto m = window(8, 10, {a, b});
  for (std::size_t i = 0; i < 8; ++i)
    for (std::size_t j = 0; j < 10; ++j) m.phase[m.index(i, j)] = (j % 5) < 3 ? 0 : 1;
  FiniteStrainOptions o;
  o.max_stretch = 1.25;
  const auto s = solve_finite_strain_window(m, o, {BC::dt}).get(BC::dt);
  for (std::size_t k = 1; k < s.stretch.size(); ++k) {
    const auto ea = uniaxial(s.stretch[k], a), eb = uniaxial(s.stretch[k], b);
    EXPECT_NEAR(s.nominal_stress[k] / (0.6 * ea.P11 + 0.4 * eb.P11), 1., 1e-8) << k;
    EXPECT_NEAR(s.lateral_stretch[k], 0.6 * ea.l2 + 0.4 * eb.l2, 1e-10) << k;
    EXPECT_NEAR(s.energy[k] / (0.6 * ea.W + 0.4 * eb.W), 1., 1e-8) << k;
  }
}

TEST(FiniteStrain, TangentIsConsistentWithTheResidual) {
  const auto m = random_checkerboard(2, 6, 2, 0.5, solid(1e9, 2.5e9), solid(1e10, 2e10), 3);
  for (double amp : {0.02, 0.1}) {
    const double e = finite_strain_tangent_error(m, amp, 11);
    std::cout << "[tangent] amplitude " << amp << " px: relative FD error " << e << std::endl;
    EXPECT_LT(e, 1e-6);
  }
}

TEST(FiniteStrain, EnergyOrderingAndHillMandelPerWindow) {
  // stiff neo-Hookean disks (contrast 10) in a neo-Hookean matrix
  const Phase matrix = solid(1e9, 2.5e9), inclusion = solid(1e10, 2.5e10);
  FiniteStrainOptions o;
  o.max_stretch = 1.2;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const auto m = random_inclusions(2, 16, 3., 0.3, matrix, inclusion, seed);
    const auto r = solve_finite_strain_window(m, o, all_bcs);
    const auto &d = r.get(BC::d), &dt = r.get(BC::dt), &t = r.get(BC::t);
    for (std::size_t k = 1; k < d.stretch.size(); ++k) {
      EXPECT_GE(d.energy[k], dt.energy[k] * (1. - 1e-9)) << "seed " << seed << " k " << k;
      EXPECT_GE(dt.energy[k], t.energy[k] * (1. - 1e-9)) << "seed " << seed << " k " << k;
      for (const auto* s : {&d, &dt, &t}) EXPECT_LT(s->hill_mandel[k], 1e-7) << to_string(s->bc);
    }
    std::cout << "[ordering] seed " << seed << " at lambda 1.2: P11 d " << d.nominal_stress.back()
              << " dt " << dt.nominal_stress.back() << " t " << t.nominal_stress.back() << "; W d "
              << d.energy.back() << " dt " << dt.energy.back() << " t " << t.energy.back()
              << std::endl;
  }
}

namespace {
// At lambda = 1 + 1e-6 the d response (lateral normal stresses free, shears fixed) is
// C11 minus the Schur complement of the normal block of the linear solver's C^d (2D:
// C11 - C12^2 / C22), the t response (dead load along x) 1 / S^t_11.
void expect_small_stretch_is_linear(const Microstructure& m) {
  FiniteStrainOptions o;
  o.max_stretch = 1. + 1e-6;
  o.load_steps = 1;
  const auto r = solve_finite_strain_window(m, o, {BC::d, BC::t});
  WindowOptions wo;
  wo.physics = Physics::elasticity;
  const auto lin = solve_window(m, wo, {BC::d, BC::t});
  const auto& C = lin.get(BC::d).C; // row-major; Voigt 11, 22[, 33], ...
  const std::size_t n = m.dim == 2 ? 3 : 6;
  double Ed = C[0];
  if (m.dim == 2) {
    Ed -= C[1] * C[n] / C[n + 1];
  } else {
    const double c1 = C[1], c2 = C[2], m11 = C[n + 1], m12 = C[n + 2], m21 = C[2 * n + 1],
                 m22 = C[2 * n + 2], det = m11 * m22 - m12 * m21;
    Ed -= (c1 * (m22 * C[n] - m12 * C[2 * n]) + c2 * (-m21 * C[n] + m11 * C[2 * n])) / det;
  }
  const double Et = 1. / lin.get(BC::t).S[0];
  EXPECT_NEAR(r.get(BC::d).nominal_stress[1] / 1e-6 / Ed, 1., 1e-5) << m.dim << "D";
  EXPECT_NEAR(r.get(BC::t).nominal_stress[1] / 1e-6 / Et, 1., 1e-5) << m.dim << "D";
  EXPECT_GT(Ed, Et);
}
} // namespace

TEST(FiniteStrain, SmallStretchIsTheLinearWindowSolversResponse) {
  expect_small_stretch_is_linear(
      random_inclusions(2, 12, 2.5, 0.3, solid(1e9, 2.5e9), solid(1e10, 2.5e10), 5));
}

TEST(FiniteStrain, InvalidInputsNameTheParameter) {
  auto m = window(4, 4, {solid(1e9, 2e9)});
  FiniteStrainOptions o;
  o.max_stretch = 1.;
  EXPECT_EQ(invalid_parameter_name([&] { solve_finite_strain_window(m, o, {BC::d}); }),
            "finite_strain/max_stretch");
  o.max_stretch = 1.1;
  o.load_steps = 0;
  EXPECT_EQ(invalid_parameter_name([&] { solve_finite_strain_window(m, o, {BC::d}); }),
            "finite_strain/load_steps");
  o.load_steps = 2;
  Phase bad = Phase::ogden_phase("matrix", {1e9, -2e8}, {2., -1.5}, 3e9);
  bad.ogden_alpha.pop_back(); // one exponent for two moduli
  m.phases = {bad};
  EXPECT_EQ(invalid_parameter_name([&] { solve_finite_strain_window(m, o, {BC::d}); }),
            "phase_0/ogden_alpha");
  EXPECT_EQ(invalid_parameter_name([] { Phase::ogden_phase("m", {1e9}, {-2.}, 3e9); }),
            "m/ogden_mu"); // mu_p alpha_p < 0
  m.phases = {Phase::tantalum()};
  EXPECT_THROW(solve_finite_strain_window(m, o, {BC::d}), InvalidParameter);
}

namespace {
// Closed-form uniaxial stress of a homogeneous Ogden phase (principal stretches, written out
// here independently of the library's matrix functions): P_a = dW/dlambda_a,
//   coupled:   P_a = sum_p mu_p lambda_a^(alpha_p - 1) - (sum_p mu_p) / lambda_a + L ln J /
//   lambda_a isochoric: P_a = sum_p mu_p J^(-alpha_p/3) (lambda_a^(alpha_p - 1) - sum_b
//   lambda_b^alpha_p
//              / (3 lambda_a)) + K ln J / lambda_a;
// lateral stretch from P_2 = 0 (3D: lambda_2 = lambda_3; plane strain: lambda_3 = 1).
struct OgdenUniaxial {
  double l2, P11, W;
};
OgdenUniaxial ogden_uniaxial(double lam, const Phase& ph, int dim) {
  const auto &mu = ph.ogden_mu, &al = ph.ogden_alpha;
  const double G = ph.shear_modulus, K = ph.bulk_modulus, L = K - 2. * G / 3.;
  auto state = [&](double l2, double& P1, double& P2, double& W) {
    const double l[3] = {lam, l2, dim == 3 ? l2 : 1.};
    const double J = l[0] * l[1] * l[2], lnJ = std::log(J);
    double P[2] = {0., 0.}, musum = 0.;
    W = 0.;
    for (std::size_t p = 0; p < mu.size(); ++p) {
      musum += mu[p];
      const double f = ph.ogden_isochoric ? std::pow(J, -al[p] / 3.) : 1.;
      double T = 0.;
      for (double x : l) T += std::pow(x, al[p]);
      W += mu[p] / al[p] * (f * T - 3.);
      for (int a = 0; a < 2; ++a)
        P[a] +=
            mu[p] * f * (std::pow(l[a], al[p] - 1.) - (ph.ogden_isochoric ? T / (3. * l[a]) : 0.));
    }
    const double vol = ph.ogden_isochoric ? K : L;
    for (int a = 0; a < 2; ++a) P[a] += (vol * lnJ - (ph.ogden_isochoric ? 0. : musum)) / l[a];
    W += 0.5 * vol * lnJ * lnJ - (ph.ogden_isochoric ? 0. : musum * lnJ);
    P1 = P[0];
    P2 = P[1];
  };
  double l2 = 1., P1, P2, W;
  for (int it = 0; it < 100; ++it) { // Newton with a central-difference slope
    const double e = 1e-7;
    double a, b, c, d;
    state(l2 + e, a, b, W);
    state(l2 - e, a, c, W);
    state(l2, a, d, W);
    const double step = d / ((b - c) / (2. * e));
    l2 -= step;
    if (std::abs(step) < 1e-15) break;
  }
  state(l2, P1, P2, W);
  return {l2, P1, W};
}
Phase ogden_matrix(bool isochoric) { // a stiff rubber-like two-term law, K = 5 G
  return Phase::ogden_phase("matrix", {1.2e9, -0.05e9}, {1.5, -2.5}, 5. * 1.0625e9, isochoric);
}
Microstructure box3(std::size_t nx, std::size_t ny, std::size_t nz, std::vector<Phase> phases) {
  Microstructure m;
  m.dim = 3;
  m.n = {nx, ny, nz};
  m.phases = std::move(phases);
  m.phase.assign(m.size(), 0);
  return m;
}
} // namespace

TEST(FiniteStrain, HomogeneousOgdenWindowIsTheClosedFormResponse2DAnd3D) {
  // tension to 1.5 and compression to 0.7 (the stretches Fig. 4c-type studies show), both forms
  for (bool iso : {false, true})
    for (int dim : {2, 3}) {
      const Phase ph = ogden_matrix(iso);
      const auto m = dim == 2 ? window(4, 3, {ph}) : box3(3, 2, 2, {ph});
      for (double lmax : {1.5, 0.7}) {
        FiniteStrainOptions o;
        o.max_stretch = lmax;
        o.load_steps = lmax > 1. ? 5 : 3;
        const auto r = solve_finite_strain_window(m, o, all_bcs);
        for (const auto& s : r.responses)
          for (std::size_t k = 1; k < s.stretch.size(); ++k) {
            const auto ex = ogden_uniaxial(s.stretch[k], ph, dim);
            const std::string at = std::string(iso ? "isochoric " : "coupled ") +
                                   std::to_string(dim) + "D " + to_string(s.bc) + " lambda " +
                                   std::to_string(s.stretch[k]);
            EXPECT_NEAR(s.nominal_stress[k] / ex.P11, 1., 1e-8) << at;
            EXPECT_NEAR(s.lateral_stretch[k], ex.l2, 1e-10) << at;
            if (dim == 3) {
              EXPECT_NEAR(s.lateral_stretch_z[k], ex.l2, 1e-10) << at;
            }
            EXPECT_NEAR(s.energy[k] / ex.W, 1., 1e-8) << at;
          }
      }
    }
}

TEST(FiniteStrain, OneTermOgdenWindowIsTheNeoHookeanWindow) {
  const Phase nh = solid(1e9, 2.5e9), og = Phase::ogden_phase("og", {1e9}, {2.}, 2.5e9);
  const Phase inc = solid(1e10, 2.5e10);
  auto a = random_inclusions(2, 10, 2., 0.3, nh, inc, 4), b = a;
  b.phases[0] = og;
  FiniteStrainOptions o;
  o.max_stretch = 1.2;
  o.load_steps = 2;
  const auto ra = solve_finite_strain_window(a, o, all_bcs),
             rb = solve_finite_strain_window(b, o, all_bcs);
  for (std::size_t c = 0; c < all_bcs.size(); ++c)
    for (std::size_t k = 1; k < 3; ++k) {
      EXPECT_NEAR(rb.responses[c].nominal_stress[k] / ra.responses[c].nominal_stress[k], 1., 1e-9);
      EXPECT_NEAR(rb.responses[c].energy[k] / ra.responses[c].energy[k], 1., 1e-9);
    }
}

TEST(FiniteStrain, ThreeDimensionalOrderingHillMandelAndAffineBound) {
  // neo-Hookean spheres (contrast 10) in an Ogden matrix, the paper's Fig. 4c combination
  for (bool iso : {false, true}) {
    const Phase matrix = ogden_matrix(iso), inclusion = solid(1.0625e10, 5.3e10);
    FiniteStrainOptions o;
    o.max_stretch = 1.3;
    o.load_steps = 2;
    const auto m = random_inclusions(3, 6, 1.5, 0.2, matrix, inclusion, iso ? 7 : 8);
    const double c = m.volume_fraction(1);
    const auto r = solve_finite_strain_window(m, o, all_bcs);
    const auto &d = r.get(BC::d), &dt = r.get(BC::dt), &t = r.get(BC::t);
    for (std::size_t k = 1; k < d.stretch.size(); ++k) {
      EXPECT_GE(d.energy[k], dt.energy[k] * (1. - 1e-9)) << k;
      EXPECT_GE(dt.energy[k], t.energy[k] * (1. - 1e-9)) << k;
      EXPECT_LE(d.energy[k],
                affine_uniaxial(d.stretch[k], {matrix, inclusion}, {1. - c, c}, 3).energy *
                    (1. + 1e-9))
          << k;
      for (const auto* s : {&d, &dt, &t}) EXPECT_LT(s->hill_mandel[k], 1e-7) << to_string(s->bc);
    }
    std::cout << "[3D ordering] " << (iso ? "isochoric" : "coupled") << " matrix, fraction " << c
              << ", lambda 1.3: W d " << d.energy.back() << " dt " << dt.energy.back() << " t "
              << t.energy.back() << "; Newton iterations per step (d):";
    for (auto n : d.newton_iterations) std::cout << " " << n;
    std::cout << std::endl;
  }
}

TEST(FiniteStrain, ThreeDimensionalSmallStretchIsTheLinearWindowSolversResponse) {
  expect_small_stretch_is_linear(
      random_inclusions(3, 6, 1.5, 0.2, ogden_matrix(false), solid(1e10, 2.5e10), 5));
}

TEST(FiniteStrain, ThreeDimensionalOgdenTangentIsConsistentWithTheResidual) {
  for (bool iso : {false, true}) {
    const auto m =
        random_checkerboard(3, 3, 2, 0.5, ogden_matrix(iso), solid(1e10, 2e10), iso ? 3 : 4);
    const double e = finite_strain_tangent_error(m, 0.05, 11);
    std::cout << "[3D tangent] " << (iso ? "isochoric" : "coupled") << ": relative FD error " << e
              << std::endl;
    EXPECT_LT(e, 1e-6);
  }
}

TEST(FiniteStrain, AStepThatDoesNotConvergeIsCutInHalfAndTheResponseIsPathIndependent) {
  // one step to lambda = 1.5 with at most 5 Newton iterations per increment does not converge:
  // the step is cut; the end state is that of 10 equal steps (hyperelastic: the same
  // equilibrium branch), to Newton's tolerance
  const auto m = random_inclusions(2, 12, 2.5, 0.3, ogden_matrix(true), solid(1e10, 5e10), 6);
  FiniteStrainOptions cut;
  cut.max_stretch = 1.5;
  cut.load_steps = 1;
  cut.max_newton_iterations = 5;
  FiniteStrainOptions fine = cut;
  fine.load_steps = 10;
  fine.max_newton_iterations = 30;
  const auto a = solve_finite_strain_window(m, cut, all_bcs),
             b = solve_finite_strain_window(m, fine, all_bcs);
  int cuts = 0;
  for (std::size_t c = 0; c < all_bcs.size(); ++c) {
    const auto &x = a.responses[c], &y = b.responses[c];
    ASSERT_EQ(x.increments.size(), x.stretch.size());
    cuts += x.increments[1] > 1;
    std::cout << "[cut] " << to_string(x.bc) << ": " << x.increments[1] << " increments, "
              << x.newton_iterations[1] << " Newton iterations" << std::endl;
    EXPECT_NEAR(x.nominal_stress[1] / y.nominal_stress.back(), 1., 1e-8) << to_string(x.bc);
    EXPECT_NEAR(x.energy[1] / y.energy.back(), 1., 1e-8) << to_string(x.bc);
    EXPECT_LT(x.hill_mandel[1], 1e-7) << to_string(x.bc);
  }
  EXPECT_GT(cuts, 0);
  // no halvings allowed: the error names the parameter and the step
  cut.max_step_halvings = 0;
  try {
    solve_finite_strain_window(m, cut, {BC::t});
    ADD_FAILURE() << "no error";
  } catch (const InvalidParameter& e) {
    EXPECT_EQ(e.parameter(), "finite_strain/load_steps");
    EXPECT_NE(std::string(e.what()).find("t step 1"), std::string::npos) << e.what();
  }
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  MPI_Finalize();
  return rc;
}

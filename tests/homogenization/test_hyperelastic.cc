// The finite-strain windows' phase laws at one material point (hyperelastic_point), against
// independent references:
//  - a one-term Ogden law with alpha = 2 is the neo-Hookean law (coupled form: the landed
//    closed form; isochoric form: the decoupled neo-Hookean G/2 (J^-2/3 I1 - 3) + K/2 ln^2 J,
//    written out here);
//  - P against central differences of W, and the tangent against central differences of P, at
//    distinct, nearly equal (relative gaps 1e-4, 1e-9, 1e-12) and equal principal stretches,
//    for a three-term Ogden law (Treloar rubber's exponents) in both forms;
//  - continuity of the tangent as two stretches meet (the divided differences do not lose
//    digits: a gap of 1e-12 gives the equal-stretch tangent to 1e-9);
//  - the small-strain limit: the isotropic moduli G = sum mu_p alpha_p / 2 and K.
#include "periscale/homogenization/finite_strain.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

using namespace periscale::homogenization;

namespace {
using M3 = std::array<double, 9>;
M3 mul(const M3& a, const M3& b) {
  M3 c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return c;
}
M3 transpose(const M3& a) {
  M3 t{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) t[3 * i + j] = a[3 * j + i];
  return t;
}
// a rotation (axis-angle) times a stretch diag(l) times another rotation: F = R1 diag(l) R2,
// principal stretches l whatever the rotations
M3 rotation(double ax, double ay, double az, double angle) {
  const double n = std::sqrt(ax * ax + ay * ay + az * az), x = ax / n, y = ay / n, z = az / n;
  const double c = std::cos(angle), s = std::sin(angle), t = 1. - c;
  return {t * x * x + c,     t * x * y - s * z, t * x * z + s * y, t * x * y + s * z, t * y * y + c,
          t * y * z - s * x, t * x * z - s * y, t * y * z + s * x, t * z * z + c};
}
M3 deformation(double l1, double l2, double l3) {
  const M3 D{l1, 0., 0., 0., l2, 0., 0., 0., l3};
  return mul(mul(rotation(1., 2., 3., 0.7), D), transpose(rotation(-2., 1., 0.5, 1.1)));
}
double max_abs(const double* a, int n) {
  double m = 0.;
  for (int i = 0; i < n; ++i) m = std::max(m, std::abs(a[i]));
  return m;
}
// Treloar's rubber (Ogden 1972): mu = 0.63, 0.0012, -0.01 MPa, alpha = 1.3, 5, -2; K = 10 G
// keeps the volumetric part from hiding the Ogden terms in a max-norm comparison
Phase rubber(bool isochoric) {
  return Phase::ogden_phase("rubber", {0.63e6, 0.0012e6, -0.01e6}, {1.3, 5.0, -2.0}, 6.0e6,
                            isochoric);
}
Phase neo_hookean(double G, double K) {
  Phase p;
  p.shear_modulus = G;
  p.bulk_modulus = K;
  return p;
}
} // namespace

TEST(Hyperelastic, OneTermOgdenWithAlphaTwoIsTheNeoHookeanLaw) {
  const double G = 1e9, K = 2.5e9;
  const Phase nh = neo_hookean(G, K), og = Phase::ogden_phase("og", {G}, {2.}, K);
  for (const M3& F : {deformation(1.3, 0.9, 0.8), deformation(1.1, 1.1, 0.7),
                      deformation(1., 1., 1.), deformation(0.6, 1.5, 1.2)}) {
    const auto a = hyperelastic_point(nh, F), b = hyperelastic_point(og, F);
    EXPECT_NEAR(b.energy, a.energy, 1e-12 * G);
    for (int i = 0; i < 9; ++i) EXPECT_NEAR(b.nominal_stress[i], a.nominal_stress[i], 1e-12 * G);
    for (int i = 0; i < 81; ++i) EXPECT_NEAR(b.tangent[i], a.tangent[i], 1e-11 * G) << i;
  }
}

TEST(Hyperelastic, IsochoricOgdenWithAlphaTwoIsTheDecoupledNeoHookeanLaw) {
  // W = G/2 (J^-2/3 I1 - 3) + K/2 ln^2 J, P = G J^-2/3 (F - I1/3 F^-T) + K ln J F^-T
  const double G = 1e9, K = 2.5e9;
  const Phase og = Phase::ogden_phase("og", {G}, {2.}, K, true);
  for (const M3& F : {deformation(1.3, 0.9, 0.8), deformation(1.1, 1.1, 0.7)}) {
    const M3 C = mul(transpose(F), F);
    const double I1 = C[0] + C[4] + C[8];
    const double J = F[0] * (F[4] * F[8] - F[5] * F[7]) - F[1] * (F[3] * F[8] - F[5] * F[6]) +
                     F[2] * (F[3] * F[7] - F[4] * F[6]);
    // F^-T = cofactor(F) / J
    const M3 FinvT{(F[4] * F[8] - F[5] * F[7]) / J, -(F[3] * F[8] - F[5] * F[6]) / J,
                   (F[3] * F[7] - F[4] * F[6]) / J, -(F[1] * F[8] - F[2] * F[7]) / J,
                   (F[0] * F[8] - F[2] * F[6]) / J, -(F[0] * F[7] - F[1] * F[6]) / J,
                   (F[1] * F[5] - F[2] * F[4]) / J, -(F[0] * F[5] - F[2] * F[3]) / J,
                   (F[0] * F[4] - F[1] * F[3]) / J};
    const double Jm = std::pow(J, -2. / 3.), lnJ = std::log(J);
    const auto b = hyperelastic_point(og, F);
    EXPECT_NEAR(b.energy, 0.5 * G * (Jm * I1 - 3.) + 0.5 * K * lnJ * lnJ, 1e-12 * G);
    for (int i = 0; i < 9; ++i)
      EXPECT_NEAR(b.nominal_stress[i], G * Jm * (F[i] - I1 / 3. * FinvT[i]) + K * lnJ * FinvT[i],
                  1e-12 * G);
  }
}

TEST(Hyperelastic, StressAndTangentMatchFiniteDifferencesAtEqualAndNearlyEqualStretches) {
  const double h = 1e-6;
  for (bool iso : {false, true}) {
    const Phase ph = rubber(iso);
    const double G = ph.shear_modulus;
    for (const auto& l : std::vector<std::array<double, 3>>{{1.4, 0.9, 0.75},
                                                            {1.3, 1.3 * (1. + 1e-4), 0.8},
                                                            {1.3, 1.3 * (1. + 1e-9), 0.8},
                                                            {1.3, 1.3 * (1. + 1e-12), 0.8},
                                                            {1.3, 1.3, 0.8},
                                                            {1.2, 1.2, 1.2},
                                                            {1., 1., 1.},
                                                            {0.7, 1.6, 1.6}}) {
      const M3 F = deformation(l[0], l[1], l[2]);
      const auto s = hyperelastic_point(ph, F);
      double eP = 0., eA = 0.;
      for (int kl = 0; kl < 9; ++kl) {
        M3 Fp = F, Fm = F;
        Fp[kl] += h;
        Fm[kl] -= h;
        const auto sp = hyperelastic_point(ph, Fp), sm = hyperelastic_point(ph, Fm);
        eP = std::max(eP, std::abs((sp.energy - sm.energy) / (2. * h) - s.nominal_stress[kl]));
        for (int iJ = 0; iJ < 9; ++iJ)
          eA = std::max(eA, std::abs((sp.nominal_stress[iJ] - sm.nominal_stress[iJ]) / (2. * h) -
                                     s.tangent[9 * iJ + kl]));
      }
      const double Pn = std::max(max_abs(s.nominal_stress.data(), 9), G),
                   An = max_abs(s.tangent.data(), 81);
      EXPECT_LT(eP / Pn, 1e-7) << (iso ? "isochoric" : "coupled") << " stretches " << l[0] << " "
                               << l[1] << " " << l[2];
      EXPECT_LT(eA / An, 1e-7) << (iso ? "isochoric" : "coupled") << " stretches " << l[0] << " "
                               << l[1] << " " << l[2];
    }
  }
}

TEST(Hyperelastic, TangentIsContinuousAsTwoStretchesMeet) {
  for (bool iso : {false, true}) {
    const Phase ph = rubber(iso);
    const auto eq = hyperelastic_point(ph, deformation(1.3, 1.3, 0.8));
    const double An = max_abs(eq.tangent.data(), 81);
    for (double gap : {1e-6, 1e-9, 1e-12}) {
      const auto ne = hyperelastic_point(ph, deformation(1.3, 1.3 * (1. + gap), 0.8));
      double e = 0.;
      for (int i = 0; i < 81; ++i) e = std::max(e, std::abs(ne.tangent[i] - eq.tangent[i]));
      // the tangent is smooth in the stretches: a change of order gap, not eps / gap
      EXPECT_LT(e / An, 10. * gap + 1e-12) << (iso ? "isochoric" : "coupled") << " gap " << gap;
    }
  }
}

TEST(Hyperelastic, SmallStrainLimitIsTheIsotropicPhase) {
  // A_iJkL at F = I: L d_iJ d_kL + G (d_ik d_JL + d_iL d_Jk), L = K - 2G/3
  for (bool iso : {false, true}) {
    const Phase ph = rubber(iso);
    const double G = ph.shear_modulus, L = ph.bulk_modulus - 2. * G / 3.;
    EXPECT_NEAR(G, 0.5 * (0.63e6 * 1.3 + 0.0012e6 * 5.0 + 0.01e6 * 2.0), 1e-9 * G);
    const auto s = hyperelastic_point(ph, {1., 0., 0., 0., 1., 0., 0., 0., 1.});
    auto d = [](int a, int b) { return a == b ? 1. : 0.; };
    for (int i = 0; i < 3; ++i)
      for (int J = 0; J < 3; ++J) {
        EXPECT_NEAR(s.nominal_stress[3 * i + J], 0., 1e-9 * G);
        for (int k = 0; k < 3; ++k)
          for (int l = 0; l < 3; ++l)
            EXPECT_NEAR(s.tangent[27 * i + 9 * J + 3 * k + l],
                        L * d(i, J) * d(k, l) + G * (d(i, k) * d(J, l) + d(i, l) * d(J, k)),
                        1e-9 * G);
      }
  }
}

// The law objects of bond_models.h on their own, against independent checks:
//  - StateLaw (LPS, Silling et al. 2007): the force state is the derivative of the strain energy
//    density, eq. (40) -> (43), by central differences; the stable step's stiffness bound bounds
//    the Hessian row by row (and equals it when every term has one sign);
//  - StrengthMixing: the kernels' branch-free blend is the rule; BondFailure's test at s0.
// (The bond-based laws' derivative test is BondLaws.ForceIsDerivativeOfPotential, test_trust.cc.)
#include "periscale/peridynamics/bond_models.h"
#include "periscale/randomfields/rng.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

using namespace periscale;
using namespace periscale::peridynamics;

// A family of 12 bonds with random reference lengths,
// partial volumes and extensions, both influence functions, K and G either side of 3K = 5G.
namespace {
struct Family {
  std::vector<double> w, r0, e, omega;
  double m = 0.;
  double theta(const std::vector<double>& ext) const {
    double t = 0.;
    for (std::size_t k = 0; k < w.size(); ++k) t += StateLaw::dilatation_term(w[k], r0[k], ext[k]);
    return StateLaw::dilatation(m, t);
  }
  double energy(double K, double G, const std::vector<double>& ext) const {
    const double th = theta(ext);
    double dev = 0.;
    for (std::size_t k = 0; k < w.size(); ++k) {
      const double ed = StateLaw::deviatoric_extension(ext[k], th, r0[k]);
      dev += w[k] * ed * ed;
    }
    return StateLaw::energy_density(K, G, m, th, dev);
  }
  // node i's own share of the pair force density on bond k, times beta V: w_k (b e_k + a r0_k)
  double force(double K, double G, const std::vector<double>& ext, std::size_t k) const {
    const double th = theta(ext);
    return w[k] / omega[k] *
           StateLaw::pair_force(omega[k], StateLaw::a(K, G, th, m), StateLaw::b(G, m), ext[k],
                                r0[k]);
  }
};
Family random_family(bool inverse_distance, std::uint64_t seed) {
  const double h = 1e-3, delta = 3 * h, V = h * h * h;
  randomfields::Xoshiro256pp rng(seed);
  Family f;
  for (int k = 0; k < 12; ++k) {
    const double r0 = h * (0.8 + 2.2 * rng.uniform_open()), beta = 0.3 + 0.7 * rng.uniform_open();
    const double om = StateLaw::influence(inverse_distance, delta, r0);
    f.r0.push_back(r0), f.omega.push_back(om), f.w.push_back(om * beta * V);
    f.e.push_back(r0 * 1e-3 * (2. * rng.uniform_open() - 1.));
    f.m += StateLaw::weighted_volume_term(f.w.back(), r0);
  }
  return f;
}
} // namespace

// Independent check: the force state is the derivative of the strain energy density (Silling et
// al. 2007, eq. (40) -> (43)): dW/de_k by central differences equals w_k (b e_k + a r0_k), to
// 1e-6 of the largest force, for every bond of the family.
TEST(StateLaw, ForceIsDerivativeOfEnergy) {
  for (bool inverse : {false, true})
    for (const auto& [K, G] : {std::pair{35e9, 28e9}, std::pair{35e9, 12e9}, std::pair{20e9, 12e9}})
      for (std::uint64_t seed : {1u, 2u, 3u}) {
        const Family f = random_family(inverse, seed);
        double scale = 0.;
        for (std::size_t k = 0; k < f.w.size(); ++k)
          scale = std::max(scale, std::abs(f.force(K, G, f.e, k)));
        ASSERT_GT(scale, 0.);
        for (std::size_t k = 0; k < f.w.size(); ++k) {
          const double de = 1e-6 * f.r0[k] * 1e-3;
          auto ep = f.e, em = f.e;
          ep[k] += de, em[k] -= de;
          const double dW = (f.energy(K, G, ep) - f.energy(K, G, em)) / (2 * de);
          EXPECT_NEAR(dW, f.force(K, G, f.e, k), 1e-6 * scale)
              << "bond " << k << " inverse_distance " << inverse << " K " << K << " G " << G;
        }
      }
}

// The stable step's stiffness bound is a bound: for every bond k, the sum over l of |d(force_k) /
// de_l| (central differences of the law's force) is at most w_k (b + r0_k dilatation_stiffness),
// and equal to it (to 1e-6) when 3K - 5G > 0, where every term of the row has one sign.
TEST(StateLaw, StiffnessBoundHoldsRowByRow) {
  for (bool inverse : {false, true})
    for (const auto& [K, G] : {std::pair{35e9, 12e9}, std::pair{20e9, 28e9}}) {
      const Family f = random_family(inverse, 7);
      double S = 0.;
      for (std::size_t k = 0; k < f.w.size(); ++k) S += f.w[k] * f.r0[k];
      const double b = StateLaw::b(G, f.m), ad = StateLaw::dilatation_stiffness(K, G, S, f.m);
      for (std::size_t k = 0; k < f.w.size(); ++k) {
        double row = 0.;
        for (std::size_t l = 0; l < f.w.size(); ++l) {
          const double de = 1e-6 * f.r0[l];
          auto ep = f.e, em = f.e;
          ep[l] += de, em[l] -= de;
          row += std::abs((f.force(K, G, ep, k) - f.force(K, G, em, k)) / (2 * de));
        }
        const double bound = f.w[k] * (b + f.r0[k] * ad);
        EXPECT_LE(row, bound * (1. + 1e-6)) << "bond " << k;
        if (3. * K - 5. * G > 0.) {
          EXPECT_NEAR(row, bound, 1e-6 * bound) << "bond " << k;
        }
      }
    }
}

// The pair rules: the blend the kernels use equals the rule itself for either choice.
TEST(StrengthMixing, KernelBlendEqualsTheRule) {
  for (const auto& [a, b] : {std::pair{2e-4, 5e-4}, std::pair{7e-3, 1e-4}, std::pair{3e-4, 3e-4}})
    for (bool minimum : {true, false}) {
      const double w = StrengthMixing::weight_of_minimum(minimum);
      EXPECT_EQ(StrengthMixing::blend(a, b, w), StrengthMixing::mixed(a, b, minimum));
      EXPECT_EQ(StrengthMixing::mixed(a, b, minimum), minimum ? std::min(a, b) : 0.5 * (a + b));
    }
  EXPECT_TRUE(BondFailure::fails(true, 1.1e-4, 1e-4));
  EXPECT_FALSE(BondFailure::fails(true, 1e-4, 1e-4)); // at s0 the bond holds
  EXPECT_FALSE(BondFailure::fails(false, 1., 1e-4));  // a broken bond does not fail again
}

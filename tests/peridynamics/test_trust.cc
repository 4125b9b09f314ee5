// Verification of the trustworthiness fixes (issue: "Trustworthy impact physics"):
//  - the vectorized half-bond kernel against a plain scalar full-gather reference written here
//    from the bond laws, on perturbed, heterogeneous, fractured (broken and closed-crack),
//    compressed lattices with contact engaged, for every bond model (run by ctest once per
//    instruction set: PERISCALE_KERNEL_ISA = generic, avx2 and the CPU's best);
//  - each bond law's force is minus the derivative of its energy (central finite differences);
//  - energy conservation at 4000 m/s without failure at the default safety factor;
//  - the property streams of one realization are independent of each other (rank correlation
//    within 4 standard errors of 0) and shared across cases (common random numbers);
//  - a closed-crack joint transmits the compressive wave, an open one barely does.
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

namespace {

struct Reference {
  std::vector<double> ax, ay, az, plastic;
  std::vector<std::uint8_t> state;
  std::size_t contacts = 0; // family pairs inside their contact distance
};

// Harmonic-rule micromodulus of the pair (the default bond rule).
double pair_micromodulus(const System& s, std::size_t i, std::size_t j) {
  const double ci = micromodulus(s.bulk_modulus[i], s.horizon());
  const double cj = micromodulus(s.bulk_modulus[j], s.horizon());
  return 2. * ci * cj / (ci + cj);
}

// The contact term of a family pair (reference length r0, current length len) added to the
// pair coefficient, counted in r.contacts when engaged.
double contact_coefficient(const System& s, std::size_t i, std::size_t j, double r0, double len,
                           Reference& r) {
  const auto& o = s.options();
  if (!o.contact.enabled) return 0.;
  const double d =
      std::min(o.contact.distance_factor * r0, o.contact.max_distance_factor * o.spacing);
  if (len >= d) return 0.;
  ++r.contacts;
  return -o.contact.contact_factor * pair_micromodulus(s, i, j) * s.node_volume() / s.horizon() *
         (d - len) / len;
}

// Plain scalar full gather: node i sums every present bond from its own end.
Reference scalar_reference(const System& s) {
  const std::size_t N = s.size(), K = s.stencil_size();
  const auto& o = s.options();
  const double delta = s.horizon(), V = s.node_volume();
  Reference r;
  r.ax.assign(N, 0.);
  r.ay.assign(N, 0.);
  r.az.assign(N, 0.);
  r.state = s.bond_state;
  // per direction (K x N at slot(i, k)), each end's copy computed on its own; the system stores
  // one value per bond (pair_slot), which both copies must equal
  if (o.bond_model == BondModel::microplastic) r.plastic.assign(K * N, 0.);
  for (const auto& b : s.bodies())
    for (std::size_t i = b.first; i < b.first + b.size(); ++i)
      for (std::size_t k = 0; k < K; ++k) {
        const auto st = s.bond_state[s.bond_slot(i, k)];
        if (st == bond_absent) continue;
        const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
        const double r0 =
            std::sqrt(std::pow(s.rx[j] - s.rx[i], 2) + std::pow(s.ry[j] - s.ry[i], 2) +
                      std::pow(s.rz[j] - s.rz[i], 2));
        const double dx = s.px[j] - s.px[i], dy = s.py[j] - s.py[i], dz = s.pz[j] - s.pz[i];
        const double len = std::sqrt(dx * dx + dy * dy + dz * dz), str = (len - r0) / r0;
        const double c = pair_micromodulus(s, i, j);
        const double w = c * s.stencil().volume_factor[k] * V;
        const double Kij = c * M_PI * std::pow(delta, 4) / 18.;
        const double sy = yield_stretch(Kij, std::min(s.yield_strength[i], s.yield_strength[j]));
        const double syc = b.material.compressive_yield_ratio * sy;
        const double s0 = std::min(s.critical_stretch[i], s.critical_stretch[j]);
        double coef = 0.;
        bool carries = st == bond_cut;
        if (st == bond_intact) {
          if (str > s0)
            r.state[s.slot(i, k)] = bond_broken;
          else
            carries = true;
        }
        double p = 0.;
        if (o.bond_model == BondModel::microplastic) {
          p = s.plastic_stretch[s.pair_slot(i, k)];
          if (carries) {
            const double se = st == bond_cut ? std::min(str, p) : str;
            p = std::clamp(p, se - sy, se + syc);
          }
          r.plastic[s.slot(i, k)] = p;
        }
        if (carries) {
          const double se = st == bond_cut ? std::min(str, p) : str;
          double e = se;
          if (o.bond_model == BondModel::microelastic) e = std::clamp(se, -syc, sy);
          if (o.bond_model == BondModel::microplastic) e = se - p;
          coef = w * e / len;
        }
        coef += contact_coefficient(s, i, j, r0, len, r);
        r.ax[i] += coef * dx / s.density[i];
        r.ay[i] += coef * dy / s.density[i];
        r.az[i] += coef * dz / s.density[i];
      }
  return r;
}

// The state-based model (LPS, Silling et al. 2007 eqs. (40)-(43)), plain scalar full gather in
// three sweeps: failure, then m and theta per node, then t_ij + t_ji per bond; contact as above.
// m: each node's weighted volume over its initial family (the kernel keeps it fixed).
std::vector<double> initial_weighted_volume(const System& s) {
  const std::size_t N = s.size(), K = s.stencil_size();
  std::vector<double> m(N, 0.);
  const double delta = s.horizon();
  for (const auto& b : s.bodies())
    for (std::size_t i = b.first; i < b.first + b.size(); ++i)
      for (std::size_t k = 0; k < K; ++k) {
        const auto st = s.bond_state[s.bond_slot(i, k)];
        if (st != bond_intact && st != bond_cut) continue;
        const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
        const double r0 =
            std::sqrt(std::pow(s.rx[j] - s.rx[i], 2) + std::pow(s.ry[j] - s.ry[i], 2) +
                      std::pow(s.rz[j] - s.rz[i], 2));
        const double omega =
            s.options().influence_function == InfluenceFunction::one ? 1. : delta / r0;
        m[i] += omega * s.stencil().volume_factor[k] * s.node_volume() * r0 * r0;
      }
  return m;
}

Reference scalar_lps_reference(const System& s, const std::vector<double>& m) {
  const std::size_t N = s.size(), K = s.stencil_size();
  const auto& o = s.options();
  const double delta = s.horizon(), V = s.node_volume();
  Reference r;
  r.ax.assign(N, 0.);
  r.ay.assign(N, 0.);
  r.az.assign(N, 0.);
  r.state = s.bond_state;
  std::vector<double> theta(N, 0.);
  auto geometry = [&](std::size_t i, std::size_t k, std::size_t j) {
    const double r0 = std::sqrt(std::pow(s.rx[j] - s.rx[i], 2) + std::pow(s.ry[j] - s.ry[i], 2) +
                                std::pow(s.rz[j] - s.rz[i], 2));
    const double dx = s.px[j] - s.px[i], dy = s.py[j] - s.py[i], dz = s.pz[j] - s.pz[i];
    const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double omega = o.influence_function == InfluenceFunction::one ? 1. : delta / r0;
    return std::array<double, 6>{r0, dx, dy, dz, len, omega * s.stencil().volume_factor[k] * V};
  };
  for (int sweep = 0; sweep < 3; ++sweep)
    for (const auto& b : s.bodies())
      for (std::size_t i = b.first; i < b.first + b.size(); ++i)
        for (std::size_t k = 0; k < K; ++k) {
          auto& st = r.state[s.slot(i, k)];
          if (st == bond_absent) continue;
          const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
          // plain variables, not a structured binding: the lambda below captures r0 (clang
          // before 16 refuses captured bindings)
          const auto g = geometry(i, k, j);
          const double r0 = g[0], dx = g[1], dy = g[2], dz = g[3], len = g[4], wbv = g[5];
          const double e = len - r0;
          if (sweep == 0) {
            if (st == bond_intact &&
                e / r0 > std::min(s.critical_stretch[i], s.critical_stretch[j]))
              st = bond_broken;
            continue;
          }
          const bool cut = st == bond_cut, carries = st == bond_intact || cut;
          const double eb = cut ? std::min(e, 0.) : e;
          if (sweep == 1) {
            if (carries) theta[i] += wbv * r0 * eb;
            continue;
          }
          double coef = 0.;
          if (st == bond_intact || (cut && e < 0.)) {
            auto t = [&](std::size_t q) { // t_qp for the bond seen from q
              const double th = 3. * theta[q] / m[q];
              return (3. * s.bulk_modulus[q] * th * r0 +
                      15. * s.shear_modulus[q] * (eb - th * r0 / 3.)) /
                     m[q];
            };
            coef = wbv * (t(i) + t(j)) / len;
          }
          coef += contact_coefficient(s, i, j, r0, len, r);
          r.ax[i] += coef * dx / s.density[i];
          r.ay[i] += coef * dy / s.density[i];
          r.az[i] += coef * dz / s.density[i];
        }
  return r;
}

// A fractured, heterogeneous, perturbed, compressed block: every branch of the kernel is hit.
System hard_lattice(BondModel model, bool heterogeneous, bool perturbed,
                    double compressive_yield_ratio = 1.) {
  const double h = 1e-3;
  SolverOptions o;
  o.spacing = h;
  o.bond_model = model;
  Material g = Material::westerly_granite();
  g.compressive_yield_ratio = compressive_yield_ratio;
  System s({{"block", g, {0, 0, 0}, {11 * h, 8 * h, 7 * h}, {0, 0, 0}}}, o);
  if (heterogeneous)
    for (std::size_t i = 0; i < s.size(); ++i) {
      randomfields::Xoshiro256pp rng(randomfields::stream_key(5, i));
      s.bulk_modulus[i] *= 0.5 + rng.uniform_open();
      s.critical_stretch[i] *= 0.5 + 20. * rng.uniform_open();
      s.yield_strength[i] *= 0.5 + rng.uniform_open();
      s.shear_modulus[i] *= 0.3 + 2. * rng.uniform_open(); // Poisson ratio varies too (lps)
    }
  if (perturbed) s.perturb_reference_positions(0.2, 11);
  s.break_bonds_through_slab({5.5 * h, 4 * h, 3.5 * h}, {1, 1, 0}, 0., -1, bond_cut);
  s.break_bonds_through_slab({8.5 * h, 4 * h, 3.5 * h}, {1, 0, 1}, 0., -1, bond_broken);
  s.finalize();
  // 14 % compression along x engages family contact (d = 0.9 |xi|), plus noise that stretches
  // some bonds past s0 and past the yield stretch
  for (std::size_t i = 0; i < s.size(); ++i) {
    randomfields::Xoshiro256pp rng(randomfields::stream_key(9, i));
    s.px[i] = s.rx[i] * 0.86 + 0.02 * h * (2. * rng.uniform_open() - 1.);
    s.py[i] = s.ry[i] + 0.02 * h * (2. * rng.uniform_open() - 1.);
    s.pz[i] = s.rz[i] + 0.02 * h * (2. * rng.uniform_open() - 1.);
  }
  return s;
}

} // namespace

// One kernel pass (compute_forces) against the reference taken before it: finite forces equal
// to within 1e-11 of the largest, the same bond states and (microplastic) plastic stretch.
void expect_kernel_pass_matches(System& s, const Reference& ref, BondModel model, int pass) {
  s.compute_forces();
  double scale = 0.;
  for (double a : ref.ax) scale = std::max(scale, std::abs(a));
  ASSERT_GT(scale, 0.);
  for (std::size_t i = 0; i < s.size(); ++i) {
    ASSERT_TRUE(std::isfinite(s.ax[i]) && std::isfinite(s.ay[i]) && std::isfinite(s.az[i]))
        << "node " << i << " kernel " << active_kernel_isa();
    ASSERT_NEAR(s.ax[i], ref.ax[i], 1e-11 * scale) << "node " << i << " pass " << pass;
    ASSERT_NEAR(s.ay[i], ref.ay[i], 1e-11 * scale) << "node " << i;
    ASSERT_NEAR(s.az[i], ref.az[i], 1e-11 * scale) << "node " << i;
  }
  EXPECT_EQ(s.bond_state, ref.state);
  if (model == BondModel::microplastic) {
    ASSERT_EQ(s.plastic_stretch.size(), s.stencil_size() / 2 * s.size()); // once per bond
    for (const auto& b : s.bodies())
      for (std::size_t i = b.first; i < b.first + b.size(); ++i)
        for (std::size_t k = 0; k < s.stencil_size(); ++k) {
          if (ref.state[s.slot(i, k)] == bond_absent) continue;
          ASSERT_NEAR(s.plastic_stretch[s.pair_slot(i, k)], ref.plastic[s.slot(i, k)], 1e-12)
              << "node " << i << " offset " << k;
        }
  }
}

class KernelVsScalar : public ::testing::TestWithParam<std::tuple<BondModel, bool, bool>> {};

TEST_P(KernelVsScalar, SameForcesStatesAndPlasticStretch) {
  const auto [model, heterogeneous, perturbed] = GetParam();
  System s = hard_lattice(model, heterogeneous, perturbed);
  const auto m0 = initial_weighted_volume(s); // before any failure
  // two passes: the second starts from evolved states (broken bonds, plastic stretch)
  for (int pass = 0; pass < 2; ++pass) {
    const Reference ref = is_state_based(model) ? scalar_lps_reference(s, m0) : scalar_reference(s);
    expect_kernel_pass_matches(s, ref, model, pass);
    if (HasFatalFailure()) return;
    EXPECT_GT(ref.contacts, 0u); // the contact branch is exercised
    std::size_t broken = 0, cut = 0;
    for (auto st : s.bond_state) broken += st == bond_broken, cut += st == bond_cut;
    EXPECT_GT(broken, 0u);
    EXPECT_GT(cut, 0u);
  }
}

// The asymmetric yield (compressive plateau at 2.5 s_y; 14 % compression puts most bonds on
// it) on the heterogeneous, perturbed, fractured lattice, through two passes.
TEST(KernelVsScalar, CompressiveYieldRatioOnHardLattice) {
  for (auto model : {BondModel::microelastic, BondModel::microplastic}) {
    System s = hard_lattice(model, true, true, 2.5);
    for (int pass = 0; pass < 2 && !HasFatalFailure(); ++pass)
      expect_kernel_pass_matches(s, scalar_reference(s), model, pass);
  }
}

INSTANTIATE_TEST_SUITE_P(
    AllModelsAndPaths, KernelVsScalar,
    ::testing::Combine(::testing::Values(BondModel::elastic_brittle, BondModel::microelastic,
                                         BondModel::microplastic, BondModel::lps),
                       ::testing::Bool(), ::testing::Bool()));

// The state-based kernel with the other influence function, omega = delta / |xi| (perturbed,
// heterogeneous, fractured, compressed), against the scalar reference.
TEST(KernelVsScalar, StateBasedInverseDistanceInfluence) {
  const double h = 1e-3;
  SolverOptions o;
  o.spacing = h;
  o.bond_model = BondModel::lps;
  o.influence_function = InfluenceFunction::inverse_distance;
  System s({{"block", Material::westerly_granite(), {0, 0, 0}, {10 * h, 8 * h, 7 * h}, {}}}, o);
  for (std::size_t i = 0; i < s.size(); ++i) {
    randomfields::Xoshiro256pp rng(randomfields::stream_key(7, i));
    s.bulk_modulus[i] *= 0.5 + rng.uniform_open();
    s.shear_modulus[i] *= 0.3 + 2. * rng.uniform_open();
  }
  s.perturb_reference_positions(0.2, 3);
  s.break_bonds_through_slab({5.5 * h, 4 * h, 3.5 * h}, {1, 1, 0}, 0., -1, bond_cut);
  s.finalize();
  for (std::size_t i = 0; i < s.size(); ++i) {
    randomfields::Xoshiro256pp rng(randomfields::stream_key(8, i));
    s.px[i] = s.rx[i] * 0.9 + 0.02 * h * (2. * rng.uniform_open() - 1.);
    s.py[i] = s.ry[i] + 0.02 * h * (2. * rng.uniform_open() - 1.);
  }
  const Reference ref = scalar_lps_reference(s, initial_weighted_volume(s));
  s.compute_forces();
  double scale = 0.;
  for (double a : ref.ax) scale = std::max(scale, std::abs(a));
  ASSERT_GT(scale, 0.);
  for (std::size_t i = 0; i < s.size(); ++i) {
    ASSERT_NEAR(s.ax[i], ref.ax[i], 1e-11 * scale) << "node " << i;
    ASSERT_NEAR(s.ay[i], ref.ay[i], 1e-11 * scale) << "node " << i;
    ASSERT_NEAR(s.az[i], ref.az[i], 1e-11 * scale) << "node " << i;
  }
  EXPECT_EQ(s.bond_state, ref.state);
}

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

// The vectorized half-bond kernel against a plain scalar full-gather reference written here
// from the bond laws, on perturbed, heterogeneous, fractured (broken and closed-crack),
// compressed lattices with contact engaged, for every bond model (run by ctest once per
// instruction set: PERISCALE_KERNEL_ISA = generic, avx2 and the CPU's best): forces, bond
// states and the plastic stretch (once per bond, both ends' reference copies equal to it).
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
  // zero accelerations and the system's bond states, before a reference sweep
  explicit Reference(const System& s)
      : ax(s.size(), 0.), ay(s.size(), 0.), az(s.size(), 0.), state(s.bond_state) {}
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

// The bond-based micromodulus profile written out here: (delta / |xi_k|)^alpha over the lattice
// lengths, scaled so that sum beta g |xi| equals sum beta |xi| (the lattice's bulk modulus).
std::vector<double> reference_profile(const System& s) {
  const auto& st = s.stencil();
  const double alpha = s.options().micromodulus_exponent;
  std::vector<double> g(st.size());
  double plain = 0., weighted = 0.;
  for (std::size_t k = 0; k < st.size(); ++k) {
    g[k] = std::pow(s.horizon() / st.length[k], alpha);
    plain += st.volume_factor[k] * st.length[k];
    weighted += st.volume_factor[k] * g[k] * st.length[k];
  }
  for (auto& v : g) v *= plain / weighted;
  return g;
}

// Plain scalar full gather: node i sums every present bond from its own end.
Reference scalar_reference(const System& s) {
  const std::size_t N = s.size(), K = s.stencil_size();
  const auto& o = s.options();
  const double delta = s.horizon(), V = s.node_volume();
  Reference r(s);
  const std::vector<double> profile = reference_profile(s);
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
        const double w = c * s.stencil().volume_factor[k] * profile[k] * V;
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
  Reference r(s);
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
                    double compressive_yield_ratio = 1., double micromodulus_exponent = 0.) {
  const double h = 1e-3;
  SolverOptions o;
  o.spacing = h;
  o.bond_model = model;
  o.micromodulus_exponent = micromodulus_exponent;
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

// A micromodulus profile (the effective model's, alpha = 1.3 and -0.8) on the uniform and the
// heterogeneous paths of every bond-based law: the kernel's per-offset factor and the
// heterogeneous rows' contact share (contact takes c alone) against the reference.
TEST(KernelVsScalar, MicromodulusProfileOnHardLattice) {
  for (double alpha : {1.3, -0.8})
    for (auto model :
         {BondModel::elastic_brittle, BondModel::microelastic, BondModel::microplastic})
      for (bool heterogeneous : {false, true}) {
        System s = hard_lattice(model, heterogeneous, true, 1., alpha);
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

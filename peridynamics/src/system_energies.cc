// Energies (system.h): kinetic, elastic (each law's potential; LPS eq. (40)) and contact, per node
// and summed in node order on any rank and thread count.
#include "periscale/peridynamics/system.h"

#include "periscale/core/errors.h"
#include "periscale/peridynamics/bond_models.h"

#include "system_detail.h"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

namespace periscale::peridynamics {

template <class F> void System::for_each_lps_bond(std::size_t i, F&& f) const {
  // f(r0, e, omega beta V) over node i's bonds that carry force; a pre-cut bond's extension
  // counts as min(e, 0) (state_kernel.inc)
  const BodyLattice& b = lattice_.bodies()[lattice_.body_index(i)];
  for (std::size_t k = 0; k < lattice_.stencil().size(); ++k) {
    const auto state = bond_state[bond_slot(i, k)];
    if (state != intact && state != bond_cut) continue;
    const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
    const std::size_t wi = kinematic_slot(i), wj = kinematic_slot(j);
    const double dx = px[wj] - px[wi], dy = py[wj] - py[wi], dz = pz[wj] - pz[wi];
    const double r0 = bond_reference_length(i, k);
    const double e = std::sqrt(dx * dx + dy * dy + dz * dz) - r0;
    f(r0, state == bond_cut ? std::min(e, 0.) : e, lps_bond_weight(r0, k));
  }
}

std::array<double, 2> System::weighted_volume_and_dilatation(std::size_t i) const {
  // eqs. (41)-(42) of Silling et al. (2007) over the bonds that carry force (state_kernel.inc)
  if (!finalized_ || !is_state_based(opt_.bond_model))
    throw std::logic_error("weighted_volume_and_dilatation: state-based model, after finalize()");
  if (!domain_.in_bond_window(i))
    throw std::logic_error("weighted_volume_and_dilatation: node " + std::to_string(i) +
                           " outside this rank's bond window");
  const double m = weighted_volume_[i - domain_.bond_lo()];
  double t = 0.;
  for_each_lps_bond(
      i, [&](double r0, double e, double w) { t += StateLaw::dilatation_term(w, r0, e); });
  return {m, StateLaw::dilatation(m, t)};
}

double System::lps_energy_density(std::size_t i) const {
  // W_i = K theta^2 / 2 + 15 G / (2 m) sum_j omega (e - theta |xi| / 3)^2 beta V (Silling et al.
  // 2007, eq. (40))
  const auto [m, theta] = weighted_volume_and_dilatation(i);
  if (!(m > 0.)) return 0.;
  double dev = 0.;
  for_each_lps_bond(i, [&, th = theta](double r0, double e, double w) {
    const double ed = StateLaw::deviatoric_extension(e, th, r0);
    dev += w * ed * ed;
  });
  const std::size_t p = i - domain_.property_lo();
  return StateLaw::energy_density(bulk_modulus[p], shear_modulus[p], m, theta, dev);
}

double System::elastic_energy_density(std::size_t i) const {
  switch (opt_.bond_model) {
  case BondModel::lps:
    return lps_energy_density(i);
  case BondModel::elastic_brittle:
    return energy_density<BondModel::elastic_brittle>(i);
  case BondModel::microelastic:
    return energy_density<BondModel::microelastic>(i);
  case BondModel::microplastic:
    break;
  }
  return energy_density<BondModel::microplastic>(i);
}

template <BondModel M>
double System::bond_energy(std::size_t i, std::size_t k, double r, std::uint8_t state, double cb,
                           double syb) const {
  // half of the micropotential w = c |xi| phi(s) of the bond law (bond_models.h) times V_j
  // beta_ij: node i's share; a pre-cut bond stores energy only in compression. cb, syb: the
  // body's micromodulus and yield stretch (uniform bodies).
  using Law = BondLaw<M>;
  const double r0 = bond_reference_length(i, k);
  const double s = (r - r0) / r0;
  const double sy = uniform_ ? syb : bond_sy_[pair_slot(i, k)];
  const double syc =
      lattice_.bodies()[lattice_.body_index(i)].material.compressive_yield_ratio * sy;
  const double p = Law::has_plastic_stretch ? plastic_stretch[pair_slot(i, k)] : 0.;
  const double se = state == bond_cut ? closed_crack_stretch(s, p) : s;
  const double wv = uniform_ ? cb * lattice_.stencil().volume_factor[k] *
                                   lattice_.stencil().micromodulus_factor[k] * volume_
                             : bond_c_[pair_slot(i, k)];
  return 0.5 * wv * r0 * Law::potential(se, sy, syc, p);
}

template <BondModel M> double System::energy_density(std::size_t i) const {
  // W_i = 1/2 sum_j w_ij V_j beta_ij
  const std::size_t K = lattice_.stencil().size();
  const BodyLattice& b = lattice_.bodies()[lattice_.body_index(i)];
  const double cb = micromodulus(b.material.bulk_modulus, delta_);
  const double syb = yield_stretch(b.material.bulk_modulus, b.material.yield_strength);
  double W = 0.;
  for (std::size_t k = 0; k < K; ++k) {
    const auto state = bond_state[bond_slot(i, k)];
    if (state != intact && state != bond_cut) continue;
    const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
    const std::size_t wi = kinematic_slot(i), wj = kinematic_slot(j);
    const double dx = px[wj] - px[wi], dy = py[wj] - py[wi], dz = pz[wj] - pz[wi];
    W += bond_energy<M>(i, k, std::sqrt(dx * dx + dy * dy + dz * dz), state, cb, syb);
  }
  return W;
}

Energies System::energies() const {
  require_bond_states("System::energies");
  // Per-node energies of this rank's nodes, summed in blocks of B nodes (block q: nodes
  // [q B, (q + 1) B)), then the block sums in block order: the same numbers on any number of
  // ranks and threads. A block cut by a rank boundary is summed in node order across it: the
  // rank before passes its running sum on (exact, and no rank holds another's per-node values).
  const std::size_t N = size(), B = 2048, n0 = domain_.own_begin(), n1 = domain_.own_end();
  std::vector<double> ek(n1 - n0), ee(n1 - n0), ec(n1 - n0); // [i - n0]
  switch (opt_.bond_model) {
  case BondModel::lps:
    // kinetic and contact as for any model; the elastic part is the state-based energy
    node_energies<BondModel::lps>(ek.data(), ee.data(), ec.data());
    break;
  case BondModel::elastic_brittle:
    node_energies<BondModel::elastic_brittle>(ek.data(), ee.data(), ec.data());
    break;
  case BondModel::microelastic:
    node_energies<BondModel::microelastic>(ek.data(), ee.data(), ec.data());
    break;
  case BondModel::microplastic:
    node_energies<BondModel::microplastic>(ek.data(), ee.data(), ec.data());
    break;
  }
  // this rank's pieces of the blocks q0 .. q1 - 1: [max(n0, q B), min(n1, (q + 1) B))
  const std::size_t q0 = n0 / B, q1 = n1 > n0 ? (n1 - 1) / B + 1 : q0;
  std::array<double, 3> carry{0., 0., 0.};
  const bool cut_before = distributed() && n0 % B != 0 && n0 < N;
  const bool cut_after = distributed() && n1 % B != 0 && n1 < N;
  if (cut_before) domain_.receive(carry.data(), 3, rank() - 1, 12);
  std::vector<std::array<double, 3>> piece(q1 - q0, {0., 0., 0.});
#pragma omp parallel for schedule(static)
  for (std::int64_t qq = std::int64_t(q0); qq < std::int64_t(q1); ++qq) {
    const std::size_t q = std::size_t(qq), c0 = std::max(n0, q * B), c1 = std::min(n1, q * B + B);
    std::array<double, 3> a = q * B < n0 ? carry : std::array<double, 3>{0., 0., 0.};
    for (std::size_t i = c0; i < c1; ++i)
      a[0] += ek[i - n0], a[1] += ee[i - n0], a[2] += ec[i - n0];
    piece[q - q0] = a;
  }
  if (cut_after) {
    // the running sum of the last block (the carry itself when this rank has no nodes)
    const std::array<double, 3> pass = q1 > q0 ? piece.back() : carry;
    domain_.send(pass.data(), 3, rank() + 1, 12);
  }
  // the blocks that end on this rank, gathered in rank order = block order
  std::vector<double> all;
  for (std::size_t q = q0; q < q1; ++q)
    if (std::min(N, q * B + B) <= n1)
      all.insert(all.end(), piece[q - q0].begin(), piece[q - q0].end());
  all = domain_.all_gather(all);
  Energies E;
  for (std::size_t q = 0; q + 2 < all.size(); q += 3) {
    E.kinetic += all[q];
    E.elastic += all[q + 1];
    E.contact += all[q + 2];
  }
  E.boundary_work = boundary_work(); // (collective; 0 without boundary conditions)
  return E;
}

template <BondModel M>
void System::node_energies(double* kinetic, double* elastic, double* contact) const {
  // Blocks of this rank's nodes, each walking the per-offset rows contiguously (node by node
  // strides by N per bond and took 0.42 s on the paper problem).
  constexpr bool state_based = M == BondModel::lps;
  using BondM =
      std::conditional_t<state_based, std::integral_constant<BondModel, BondModel::elastic_brittle>,
                         std::integral_constant<BondModel, M>>;
  const std::size_t K = lattice_.stencil().size(), B = 2048;
  const std::size_t n0 = domain_.own_begin(), n1 = domain_.own_end(), nb = (n1 - n0 + B - 1) / B;
  const double df = opt_.contact.distance_factor;
  const double dmax = opt_.contact.max_distance_factor * opt_.spacing;
  std::vector<double> cb(lattice_.bodies().size()), syb(lattice_.bodies().size()),
      kcb(lattice_.bodies().size());
  for (std::size_t q = 0; q < lattice_.bodies().size(); ++q) {
    const auto& m = lattice_.bodies()[q].material;
    cb[q] = micromodulus(m.bulk_modulus, delta_);
    syb[q] = yield_stretch(m.bulk_modulus, m.yield_strength);
    kcb[q] = ContactLaw::stiffness(opt_.contact.contact_factor, cb[q], volume_, delta_);
  }
#pragma omp parallel for schedule(static)
  for (std::int64_t blk = 0; blk < std::int64_t(nb); ++blk) {
    const std::size_t c0 = n0 + std::size_t(blk) * B, c1 = std::min(n1, c0 + B);
    for (std::size_t i = c0; i < c1; ++i) {
      const std::size_t s = kinematic_slot(i);
      kinetic[i - n0] = lattice_.active(i)
                            ? 0.5 * node_mass(i) * (vx[s] * vx[s] + vy[s] * vy[s] + vz[s] * vz[s])
                            : 0.;
      elastic[i - n0] = 0.;
      contact[i - n0] = 0.;
    }
    for (std::size_t k = 0; k < K; ++k)
      for (std::size_t i = c0; i < c1; ++i) {
        const auto state = bond_state[bond_slot(i, k)];
        if (state == absent) continue;
        const std::size_t bi = lattice_.body_index(i);
        const std::size_t j = std::size_t(std::int64_t(i) + lattice_.bodies()[bi].linear_offset[k]);
        const std::size_t wi = kinematic_slot(i), wj = kinematic_slot(j);
        const double dx = px[wj] - px[wi], dy = py[wj] - py[wi], dz = pz[wj] - pz[wi];
        const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
        if (!state_based && (state == intact || state == bond_cut))
          elastic[i - n0] += bond_energy<BondM::value>(i, k, r, state, cb[bi], syb[bi]);
        if (opt_.contact.enabled) { // family pairs (applied in the bond kernel): same potential
          const double d = ContactLaw::distance(df, dmax, bond_reference_length(i, k));
          if (r >= d) continue;
          const double kc =
              uniform_ ? kcb[bi]
                       : bond_c_[pair_slot(i, k)] *
                             ContactLaw::per_bond_row(opt_.contact.contact_factor,
                                                      lattice_.stencil().volume_factor[k] *
                                                          lattice_.stencil().micromodulus_factor[k],
                                                      delta_);
          // each unordered pair is seen from both ends: half of k V (d - r)^2 / 2 each
          contact[i - n0] += 0.5 * ContactLaw::potential(kc, d, r) * volume_;
        }
      }
    for (std::size_t i = c0; i < c1; ++i) {
      if (state_based)
        elastic[i - n0] = lattice_.active(i) ? lps_energy_density(i) * volume_ : 0.;
      else
        elastic[i - n0] *= volume_;
      if (opt_.contact.enabled)
        for (std::size_t p = contact_.list.begin(i); p < contact_.list.end(i); ++p) {
          const std::size_t wi = kinematic_slot(i), wj = contact_.partner_slot[p];
          const double dx = px[wj] - px[wi], dy = py[wj] - py[wi], dz = pz[wj] - pz[wi];
          const double r = std::sqrt(dx * dx + dy * dy + dz * dz), d = contact_.list.d[p];
          // pair potential k V (d - r)^2 / 2 per unordered pair (each seen twice)
          contact[i - n0] += 0.5 * ContactLaw::potential(contact_.stiffness[p], d, r) * volume_;
        }
    }
  }
}

} // namespace periscale::peridynamics

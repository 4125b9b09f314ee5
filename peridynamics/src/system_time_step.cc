// The stable time step: Silling & Askari (2005) eq. (31) over each node's bonds, the state-based
// bound (StateLaw) and the contact springs (system.h).
#include "periscale/peridynamics/system.h"

#include "periscale/core/errors.h"
#include "periscale/peridynamics/bond_models.h"

#include "system_detail.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace periscale::peridynamics {

void System::set_time_step(double dt) {
  if (!finalized_ || step_ != 0)
    throw std::logic_error("set_time_step: after finalize(), before step()");
  const double limit = std::min(dt_stable_, dt_kinematic_);
  if (!(dt > 0.) || dt > limit)
    throw InvalidParameter("System::set_time_step(dt)", format_double(dt),
                           "(0, " + format_double(limit) + "] s (the stable step)");
  dt_ = dt;
}

std::size_t System::contact_partner_count() const {
  std::size_t n = 0;
  if (opt_.contact.enabled)
    for (std::size_t k = 0; k < lattice_.stencil().size(); ++k)
      n += lattice_.stencil().length[k] <= opt_.contact.max_distance_factor * opt_.spacing;
  return n;
}

std::vector<double> System::node_stable_time_steps() const {
  if (!finalized_) // the micromodulus and the weighted volumes come from finalize
    throw std::logic_error("System::node_stable_time_steps: after finalize()");
  if (distributed())
    throw std::logic_error("System::node_stable_time_steps reads every node's bonds: on one rank "
                           "only (a distributed system holds its bond window)");
  return stable_time_steps(0, size());
}

std::vector<double> System::stable_time_steps(std::size_t lo, std::size_t hi) const {
  // Silling & Askari (2005) 1D linearized bound over node i's bonds, sum_j V_j c_ij / |xi_ij|
  // (every bond law's tangent stiffness is at most c), plus the contact springs: a contact
  // partner adds k = contact_factor c V / delta (ContactLaw). We count as partners the lattice
  // neighbours within the largest contact distance (the ones that engage first; 6 on a cubic
  // lattice), each with (c_i + c_max)/2, an upper bound of the pair's (harmonic) stiffness.
  // Nodes [lo, hi) at [i - lo]; each node's sum in the same order whatever the range.
  std::vector<double> sum(hi - lo, 0.), dt(hi - lo, inf);
  if (is_state_based(opt_.bond_model))
    add_lps_stiffness_bound(lo, hi, sum);
  else
    for_each_present_bond(
        [&](std::size_t i, std::size_t k, std::size_t j) {
          const double c = pair_stiffness(node_micromodulus(i), node_micromodulus(j)) * 0.5 *
                           (surface_factor(i) + surface_factor(j));
          sum[i - lo] += lattice_.stencil().volume_factor[k] *
                         lattice_.stencil().micromodulus_factor[k] * volume_ * c /
                         bond_reference_length(i, k);
        },
        lo, hi);
  const std::size_t partners = contact_partner_count();
  if (partners > 0) {
    const double cmax = largest_micromodulus_; // over every node (finalize)
    for (std::size_t i = lo; i < hi; ++i) {
      const double ci = node_micromodulus(i), c = std::max(ci, 0.5 * (ci + cmax));
      sum[i - lo] +=
          double(partners) * ContactLaw::stiffness(opt_.contact.contact_factor, c, volume_, delta_);
    }
  }
  for (std::size_t i = lo; i < hi; ++i)
    if (lattice_.active(i) && sum[i - lo] > 0)
      dt[i - lo] = std::sqrt(2. * density[i - domain_.property_lo()] / sum[i - lo]);
  return dt;
}

void System::add_lps_stiffness_bound(std::size_t lo, std::size_t hi,
                                     std::vector<double>& sum) const {
  // Per-node Gershgorin-type bound of the linearized LPS operator (ours, docs/peridynamics.md),
  // in the form of the Silling-Askari sum: with t_ij = omega (b_i e + a_i |xi|) (state_kernel.inc),
  //   sum_i = sum_j omega (b_i + b_j) beta V                     (direct bond stiffness)
  //         + 3 |3K_i - 5G_i| S_i^2 / m_i^2                       (theta_i through all of i's
  //         bonds)
  //         + sum_j omega |xi| beta V 3 |3K_j - 5G_j| S_j / m_j^2 (theta_j of each neighbour),
  // S_i = sum_j omega |xi| beta V. For nu = 1/4 (3K = 5G) and omega = delta/|xi| it is the
  // bond-based sum with c = 30 G delta / m, the model's exact bond-based equivalent.
  // Nodes [lo, hi) into sum[i - lo]; m and S over the bond window (index i - domain_.bond_lo()),
  // which holds [lo, hi) and the far ends of their bonds (the rank's nodes, or every node).
  const std::size_t w0 = domain_.bond_lo(), w1 = domain_.bond_lo() + domain_.bond_stride();
  const std::vector<double>& m = weighted_volume_;
  std::vector<double> S(domain_.bond_stride(), 0.);
  auto carries = [&](std::size_t i, std::size_t k) {
    const auto st = setup_state(i, k);
    return st == intact || st == bond_cut;
  };
  for_each_present_bond(
      [&](std::size_t i, std::size_t k, std::size_t) {
        if (!carries(i, k)) return;
        const double r0 = bond_reference_length(i, k);
        S[i - w0] += lps_bond_weight(r0, k) * r0;
      },
      w0, w1);
  auto bfac = [&](std::size_t i) {
    return StateLaw::b(shear_modulus[i - domain_.property_lo()], m[i - w0]);
  };
  auto afac = [&](std::size_t i) {
    const std::size_t w = i - domain_.property_lo();
    return StateLaw::dilatation_stiffness(bulk_modulus[w], shear_modulus[w], S[i - w0], m[i - w0]);
  };
  for_each_present_bond(
      [&](std::size_t i, std::size_t k, std::size_t j) {
        if (!carries(i, k)) return;
        const double r0 = bond_reference_length(i, k);
        const double w = lps_bond_weight(r0, k);
        sum[i - lo] += w * (bfac(i) + bfac(j)) + w * r0 * afac(j);
      },
      lo, hi);
  for (std::size_t i = lo; i < hi; ++i) sum[i - lo] += afac(i) * S[i - w0];
}

} // namespace periscale::peridynamics

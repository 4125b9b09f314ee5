// System::finalize, step by step: the rank's slabs and windows, the derived node and bond
// properties, the time step and the window's state (system.h).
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

void System::finalize() {
  if (finalized_ && distributed()) // the property fields hold the property window now
    throw std::logic_error("System::finalize() called twice under distribute()");
  // one rank holds every node's bond states anyway; a distributed system allocates only its
  // window once decompose() has chosen it, and reads the lattice's states with the recorded
  // set-up changes until then
  if (!distributed()) materialize_bond_state();
  validate_node_properties();
  choose_slabs_and_windows();
  derive_node_properties();
  choose_time_step();
  allocate_window_state();
  derive_bond_properties();
  finalized_ = true;
  if (opt_.contact.enabled) build_contact_list();
  if (!boundaries_.empty()) select_boundary_nodes();
  if (!loads_.empty()) select_load_nodes();
  compute_forces();
}

void System::validate_node_properties() const {
  const std::size_t N = size();
  // Every property must be valid at every node: the first bad one is named.
  for (std::size_t i = 0; i < N; ++i) {
    if (!lattice_.active(i)) continue;
    const std::string who = lattice_.bodies()[body_of(i)].name;
    auto check = [&](const char* what, double v) {
      if (!(v > 0.) || !std::isfinite(v))
        throw InvalidParameter(who + "/" + what, format_double(v), "(0, inf)",
                               "node " + std::to_string(i));
    };
    check("density", density[i]);
    check("bulk_modulus", bulk_modulus[i]);
    check("yield_strength", yield_strength[i]);
    check("critical_stretch", critical_stretch[i]);
    if (is_state_based(opt_.bond_model)) check("shear_modulus", shear_modulus[i]);
  }
  // The state-based model's weighted volume already accounts for a node's missing bonds.
  if (is_state_based(opt_.bond_model) && opt_.surface_correction != SurfaceCorrection::none)
    throw InvalidParameter("discretization/surface_correction", to_string(opt_.surface_correction),
                           "none with solver/bond_model = " + to_string(opt_.bond_model) +
                               " (its weighted volume m already follows free surfaces)");
}

void System::choose_slabs_and_windows() {
  // reaction buffers of the half-bond kernel: one per slab distance 1..max |offset_x|
  reaction_slabs_ = 0;
  for (const auto& o : lattice_.stencil().offset)
    if (o[0] > 0) reaction_slabs_ = std::max(reaction_slabs_, std::size_t(o[0]));
  // The rank's slabs first (from the bond counts), so that the weighted volumes and the stable
  // step need scratch for the rank's nodes only; every rank computes the same cut.
  decompose();
  set_bond_window();
  // The caller's per-node fields are cut to the rank's property window now, before anything
  // derived from them exists, so that the micromodulus and the surface factors are never held
  // for every node (the set-up's peak); everything below reads the window only (the rank's
  // nodes, the far ends of their bonds and the bonds' far ends beyond those).
  keep_property_window();
}

void System::derive_node_properties() {
  const std::size_t K = lattice_.stencil().size();
  const std::size_t p0 = domain_.property_lo(),
                    p1 = domain_.property_lo() + domain_.property_stride();
  micromodulus_.resize(domain_.property_stride());
  for (std::size_t i = p0; i < p1; ++i)
    micromodulus_[i - p0] = micromodulus(bulk_modulus[i - p0], delta_);
  // Then what reads the bonds of other nodes: surface factors, weighted volumes, the stable
  // step. Reference lengths come from the reference positions until bond_length_ exists (the
  // same expression).
  // Surface correction (energy method, one isotropic dilatation): node factor
  // g_i = W_bulk / W_i with W_i = sum over its bonds of beta_k r0; bond factor (g_i + g_j)/2.
  surface_factor_.clear();
  if (opt_.surface_correction == SurfaceCorrection::energy) {
    surface_factor_.assign(domain_.property_stride(), 1.);
    double bulk = 0.;
    for (std::size_t k = 0; k < K; ++k)
      bulk += lattice_.stencil().volume_factor[k] * lattice_.stencil().micromodulus_factor[k] *
              lattice_.stencil().length[k];
    for (std::size_t i = p0; i < p1; ++i) {
      double w = 0.;
      for (std::size_t k = 0; k < K; ++k)
        if (setup_state(i, k) != absent)
          w += lattice_.stencil().volume_factor[k] * lattice_.stencil().micromodulus_factor[k] *
               bond_reference_length(i, k);
      surface_factor_[i - p0] = w > 0 ? bulk / w : 1.;
    }
  }
  // Uniform bodies (one material, no surface correction) use constants in the force loop: every
  // rank tests its window and all must agree (the kernel variant is part of the bit pattern).
  uniform_ = opt_.surface_correction == SurfaceCorrection::none;
  for (std::size_t i = p0; i < p1 && uniform_; ++i) {
    const Material& m = lattice_.bodies()[lattice_.body_index(i)].material;
    if (bulk_modulus[i - p0] != m.bulk_modulus || critical_stretch[i - p0] != m.critical_stretch ||
        yield_strength[i - p0] != m.yield_strength)
      uniform_ = false;
  }
  uniform_ = domain_.all(uniform_);
  // the stiffest micromodulus of any node (the contact springs' bound in the stable step)
  largest_micromodulus_ = 0.;
  for (std::size_t i = domain_.own_begin(); i < domain_.own_end(); ++i)
    if (lattice_.active(i))
      largest_micromodulus_ = std::max(largest_micromodulus_, node_micromodulus(i));
  largest_micromodulus_ = domain_.max(largest_micromodulus_);
  if (is_state_based(opt_.bond_model)) {
    // m over the family the node starts with, then fixed (state_kernel.inc says why); over the
    // bond window (every node on one rank), what the kernel and the stable step read
    weighted_volume_.assign(domain_.bond_stride(), 0.);
    for_each_present_bond(
        [&](std::size_t i, std::size_t k, std::size_t) {
          const auto st = setup_state(i, k);
          if (st != intact && st != bond_cut) return;
          const double r0 = bond_reference_length(i, k);
          weighted_volume_[i - domain_.bond_lo()] +=
              StateLaw::weighted_volume_term(lps_bond_weight(r0, k), r0);
        },
        domain_.bond_lo(), domain_.bond_lo() + domain_.bond_stride());
  }
}

void System::choose_time_step() {
  // Stable time step, Silling & Askari (2005) eq. (31) (1D linearized analysis):
  // dt_i = sqrt(2 rho_i / sum_j V_j C_ij), C_ij = c_ij / |xi_ij| over node i's actual bonds.
  // The contact springs of the partners within reach are part of it (node_stable_time_steps).
  // Each rank its own nodes, then the minimum over the ranks (exact: the one-rank value).
  {
    const auto dts = stable_time_steps(domain_.own_begin(), domain_.own_end());
    dt_stable_ = inf;
    for (std::size_t i = domain_.own_begin(); i < domain_.own_end(); ++i)
      if (lattice_.active(i)) dt_stable_ = std::min(dt_stable_, dts[i - domain_.own_begin()]);
    dt_stable_ = domain_.min(dt_stable_);
  }
  contact_partners_dt_ = contact_partner_count();
  // Contact travel bound: a node must not cross a sizeable part of the contact distance in one
  // step, or the penalty force is resolved too coarsely (energy grows; at 1 mm / 4000 m/s and
  // S = 0.8 a node moved 0.64 h per step). Not scaled by S.
  dt_kinematic_ = inf;
  if (opt_.contact.enabled) {
    double vmax = 0.; // over every node: each rank its own, then the maximum (exact)
    for (std::size_t i = domain_.own_begin(); i < domain_.own_end(); ++i) {
      const std::size_t s = kinematic_slot(i);
      if (lattice_.active(i))
        vmax = std::max(vmax, std::sqrt(vx[s] * vx[s] + vy[s] * vy[s] + vz[s] * vz[s]));
    }
    vmax = domain_.max(vmax);
    const double dmin =
        std::min(opt_.contact.distance_factor, opt_.contact.max_distance_factor) * opt_.spacing;
    if (vmax > 0.) dt_kinematic_ = opt_.contact.max_travel_fraction * dmin / vmax;
  }
  dt_ = std::min(opt_.safety_factor * dt_stable_, dt_kinematic_);
}

void System::allocate_window_state() {
  const std::size_t K = lattice_.stencil().size();
  // From here on every per-bond array, the bond states included, holds only the rank's bond
  // window, so that their memory falls as 1/P (the property fields were cut first: the cut does
  // not add to the peak).
  build_exchange(); // the halo (slots in the window cut above)
  // accelerations over the bond window (the kernel's slabs and R ahead; one rank: every node)
  for (auto* v : {&ax, &ay, &az}) std::vector<double>(domain_.bond_stride(), 0.).swap(*v);
  materialize_bond_state(); // this rank's window only (one rank: done above)
  // bodies with closed-crack bonds take the kernel variant that handles them (cut bonds only
  // arise before finalize: nothing turns a bond into one later); from the owners' rows, so
  // that every rank picks the one-rank variant
  has_cut_.assign(lattice_.bodies().size(), 0);
  for (std::size_t bi = 0; bi < lattice_.bodies().size(); ++bi) {
    const auto& b = lattice_.bodies()[bi];
    const std::size_t lo = std::max(b.first, domain_.own_begin()),
                      hi = std::min(b.first + b.size(), domain_.own_end());
    for (std::size_t k = 0; k < K && !has_cut_[bi]; ++k)
      for (std::size_t i = lo; i < hi; ++i)
        if (bond_state[bond_slot(i, k)] == bond_cut) {
          has_cut_[bi] = 1;
          break;
        }
  }
  domain_.max(has_cut_.data(), has_cut_.size());
}

void System::derive_bond_properties() {
  const std::size_t K = lattice_.stencil().size();
  const std::size_t window_lo = domain_.bond_lo(),
                    window_hi = domain_.bond_lo() + domain_.bond_stride();
  inv_density_.resize(domain_.bond_stride()); // what the kernel divides by: the bond window
  for (std::size_t i = window_lo; i < window_hi; ++i)
    inv_density_[i - window_lo] = 1. / density[i - domain_.property_lo()];
  reaction_.assign(reaction_slabs_ * 3 * domain_.bond_stride(), 0.); // slab distance 1..R, x/y/z
  if (lattice_.perturbed()) {
    bond_length_.assign(domain_.bond_stride() * K, 0.);
    for_each_present_bond(
        [&](std::size_t i, std::size_t k, std::size_t j) {
          const auto ri = reference_position(i), rj = reference_position(j);
          const double dx = rj[0] - ri[0], dy = rj[1] - ri[1], dz = rj[2] - ri[2];
          bond_length_[bond_slot(i, k)] = std::sqrt(dx * dx + dy * dy + dz * dz);
        },
        window_lo, window_hi);
  }
  if (!uniform_) {
    // once per bond (pair_slot): from the end with the forward offset, which the kernels read
    bond_c_.assign(domain_.bond_stride() * (K / 2), 0.);
    bond_sy_.assign(domain_.bond_stride() * (K / 2), 0.);
    for_each_present_bond(
        [&](std::size_t i, std::size_t k, std::size_t j) {
          if (k < K / 2) return;
          const double c = pair_stiffness(node_micromodulus(i), node_micromodulus(j));
          const double g = 0.5 * (surface_factor(i) + surface_factor(j));
          bond_c_[pair_slot(i, k)] = c * g * lattice_.stencil().volume_factor[k] *
                                     lattice_.stencil().micromodulus_factor[k] * volume_;
          const double Kij = c * M_PI * std::pow(delta_, 4) / 18.;
          const double Y =
              pair_strength(yield_strength[i - domain_.property_lo()],
                            yield_strength[j - domain_.property_lo()], opt_.yield_rule);
          bond_sy_[pair_slot(i, k)] = yield_stretch(Kij, Y);
        },
        window_lo, window_hi);
  }
  if (opt_.bond_model == BondModel::microplastic)
    plastic_stretch.assign(domain_.bond_stride() * (K / 2), 0.); // once per bond (pair_slot)
  if (is_state_based(opt_.bond_model))
    for (auto* v : {&dilatation_, &lps_a_, &lps_b_}) v->assign(domain_.bond_stride(), 0.);
}

void System::decompose() {
  // Work of a slab: its forward half-bonds (the kernel computes each bond once, from there).
  // Slabs of all bodies in body order are cut into ranks() contiguous runs, so a rank's nodes are
  // one index range. A rank that starts inside a body also recomputes, from the R slabs behind
  // its first one, the bonds that reach its slabs (bond_kernel.inc); the cut balances that too.
  // Every rank computes the same cut from the same state.
  const std::size_t K = lattice_.stencil().size(), N = size(), R = reaction_slabs_;
  if (!distributed()) {
    domain_.set_node_ranges({0}, {int(N)});
    std::vector<std::size_t> slabs;
    for (const auto& b : lattice_.bodies()) slabs.insert(slabs.end(), {0, b.n[0]});
    domain_.set_owned(0, N, std::move(slabs));
    return;
  }
  std::vector<std::size_t> slab_node, slab_body; // first node and body of every slab
  std::vector<double> work;
  // reach[g * (R + 1) + m]: slab g's forward bonds with offset_x >= m (m = 1..R), the part of it
  // that a rank starting m slabs ahead recomputes (all of them for the state-based kernel,
  // which recomputes whole slabs)
  std::vector<double> reach;
  const bool whole_slabs = is_state_based(opt_.bond_model);
  for (std::size_t bi = 0; bi < lattice_.bodies().size(); ++bi) {
    const auto& b = lattice_.bodies()[bi];
    const std::size_t sl = b.n[1] * b.n[2];
    for (std::size_t ix = 0; ix < b.n[0]; ++ix) {
      const std::size_t i0 = b.first + ix * sl;
      std::vector<double> by_dx(R + 1, 0.); // present forward bonds by offset_x
      for (std::size_t k = K / 2; k < K; ++k)
        for (std::size_t q = 0; q < sl; ++q)
          by_dx[std::size_t(lattice_.stencil().offset[k][0])] += setup_state(i0 + q, k) != absent;
      double w = 0.;
      for (double c : by_dx) w += c;
      slab_node.push_back(i0);
      slab_body.push_back(bi);
      work.push_back(w + 1.); // + 1: nodes of a bondless slab still cost a little
      reach.push_back(0.);
      for (std::size_t m = 1; m <= R; ++m) {
        double r = 0.;
        for (std::size_t d = whole_slabs ? 0 : m; d <= R; ++d) r += by_dx[d];
        reach.push_back(r);
      }
    }
  }
  const std::size_t S = work.size();
  const std::vector<std::size_t> cut = domain_.balance_slabs({work, reach, slab_body, R});
  auto node_of = [&](std::size_t g) { return g < S ? slab_node[g] : N; };
  const std::size_t P = std::size_t(ranks()), me = std::size_t(rank());
  std::vector<int> first(P), count(P);
  for (std::size_t q = 0; q < P; ++q) {
    const std::size_t a = node_of(cut[q]), b = node_of(cut[q + 1]);
    first[q] = int(a);
    count[q] = int(b - a);
  }
  domain_.set_node_ranges(std::move(first), std::move(count));
  std::vector<std::size_t> slab_own(2 * lattice_.bodies().size(), 0);
  for (std::size_t g = cut[me]; g < cut[me + 1]; ++g) {
    const std::size_t bi = slab_body[g],
                      sl = lattice_.bodies()[bi].n[1] * lattice_.bodies()[bi].n[2];
    const std::size_t ix = (slab_node[g] - lattice_.bodies()[bi].first) / sl;
    if (slab_own[2 * bi] == slab_own[2 * bi + 1]) slab_own[2 * bi] = ix;
    slab_own[2 * bi + 1] = ix + 1;
  }
  domain_.set_owned(node_of(cut[me]), node_of(cut[me + 1]), std::move(slab_own));
  if (N > std::size_t(std::numeric_limits<int>::max()))
    throw std::runtime_error("domain decomposition: more than 2^31 nodes");
  domain_.set_halo_slabs((is_state_based(opt_.bond_model) ? 2 : 1) * reaction_slabs_);
}

void System::set_bond_window() {
  // The nodes whose per-bond doubles the kernel reads or writes: per body, the slabs this rank
  // computes, [force_begin = own - R, own_end), and the R slabs ahead (the far ends of their
  // forward bonds, and the LPS dilatation pass). The rank's slabs are one run across the
  // bodies, so the union is one node range.
  if (!distributed()) {
    domain_.set_bond_window(0, size());
    return;
  }
  const auto [lo, hi] = domain_.owned_slabs_and(lattice_.bodies(), reaction_slabs_);
  domain_.set_bond_window(lo, hi);
}

void System::keep_property_window() {
  // The bond window and the R slabs beyond it each side: the dilatation pass of the
  // state-based kernel reads the critical stretch at the far ends of the bonds of the bond
  // window. Cut in place (rows moved down, the pages past the window given back), as the bond
  // states are.
  if (!distributed()) return;
  const auto [lo, hi] = domain_.owned_slabs_and(lattice_.bodies(), 2 * reaction_slabs_);
  auto keep = [](std::vector<double>& v, std::size_t from, std::size_t count) {
    if (v.empty()) return;
    if (from > 0) std::memmove(v.data(), v.data() + from, count * sizeof(double));
    release_pages_past(v, count);
  };
  for (auto* v : {&density, &bulk_modulus, &yield_strength, &critical_stretch, &shear_modulus, &rx,
                  &ry, &rz, &px, &py, &pz, &vx, &vy, &vz})
    keep(*v, lo, hi - lo);
  domain_.set_property_window(lo, hi);
}

} // namespace periscale::peridynamics

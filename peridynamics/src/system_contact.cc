// Contact (system.h): the Verlet list over the ranks' candidates, its staleness test, and the
// contact forces between nodes of different bodies or fragments (ContactLaw).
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

// ---------------------------------------------------------------------------------------------
// Contact: Verlet list of pairs closer than d_ij + skin, from a cell list of the current
// positions; rebuilt once any node has moved more than skin/2 since the last build.
bool System::contact_list_stale() const {
  // A pair's status can change only if the two ends moved by `skin` relative to each other
  // since the build. |du_i - du_j| <= |du_i - u_c| + |du_j - u_c| for any u_c; we take u_c the
  // centre of the displacements' bounding box, so a rigid drift of everything (or half of a
  // relative drift) costs nothing: stale iff 2 max_i |du_i - u_c| >= skin.
  if (!contact_.built()) return true;
  // each rank its own nodes; min, max and "or" are exact, so every rank decides alike
  const std::int64_t i0 = std::int64_t(domain_.own_begin()), N = std::int64_t(domain_.own_end());
  // the own nodes' slots are consecutive: node i at s0 + (i - i0) (Domain::slot)
  const std::int64_t s0 = N > i0 ? std::int64_t(kinematic_slot(std::size_t(i0))) : 0;
  double lo0 = INFINITY, lo1 = INFINITY, lo2 = INFINITY, hi0 = -INFINITY, hi1 = -INFINITY,
         hi2 = -INFINITY;
#pragma omp parallel for schedule(static) reduction(min                                            \
                                                    : lo0, lo1, lo2) reduction(max                 \
                                                                               : hi0, hi1, hi2)
  for (std::int64_t i = i0; i < N; ++i) {
    if (!lattice_.active(i)) continue;
    const std::size_t o = std::size_t(i - i0), w = std::size_t(s0 + (i - i0));
    const double dx = px[w] - bx_[o], dy = py[w] - by_[o], dz = pz[w] - bz_[o];
    lo0 = std::min(lo0, dx), hi0 = std::max(hi0, dx);
    lo1 = std::min(lo1, dy), hi1 = std::max(hi1, dy);
    lo2 = std::min(lo2, dz), hi2 = std::max(hi2, dz);
  }
  if (distributed()) {
    double lo[3] = {lo0, lo1, lo2}, hi[3] = {hi0, hi1, hi2};
    domain_.min(lo, 3);
    domain_.max(hi, 3);
    lo0 = lo[0], lo1 = lo[1], lo2 = lo[2], hi0 = hi[0], hi1 = hi[1], hi2 = hi[2];
  }
  const double c0 = 0.5 * (lo0 + hi0), c1 = 0.5 * (lo1 + hi1), c2 = 0.5 * (lo2 + hi2);
  const double lim = 0.25 * std::pow(opt_.contact.skin_factor * opt_.spacing, 2);
  bool stale = false;
#pragma omp parallel for schedule(static) reduction(|| : stale)
  for (std::int64_t i = i0; i < N; ++i) {
    if (!lattice_.active(i)) continue;
    const std::size_t o = std::size_t(i - i0), w = std::size_t(s0 + (i - i0));
    const double dx = px[w] - bx_[o] - c0, dy = py[w] - by_[o] - c1, dz = pz[w] - bz_[o] - c2;
    if (dx * dx + dy * dy + dz * dz >= lim) stale = true;
  }
  return domain_.any(stale);
}

std::vector<std::uint32_t>
System::contact_candidates(std::vector<std::pair<std::uint32_t, double>>& remote_micromodulus,
                           std::vector<double>& remote_position) {
  // This rank's nodes, then every node of another rank that lies within reach (largest contact
  // distance + skin) of the bounding box of this rank's current positions: a superset of the
  // nodes within reach of any of its nodes, which is all the search needs (contact_list.h).
  // Their owners send their current positions and micromoduli (the contact spring's stiffness;
  // a rank keeps only its property window), so nothing is gathered from every rank.
  const std::size_t P = std::size_t(ranks());
  const double reach = (opt_.contact.max_distance_factor + opt_.contact.skin_factor) * opt_.spacing;
  std::array<double, 6> box{inf, inf, inf, -inf, -inf, -inf};
  for (std::size_t i = domain_.own_begin(); i < domain_.own_end(); ++i) {
    if (!lattice_.active(i)) continue;
    const double x[3] = {px[kinematic_slot(i)], py[kinematic_slot(i)], pz[kinematic_slot(i)]};
    for (int a = 0; a < 3; ++a)
      box[a] = std::min(box[a], x[a]), box[3 + a] = std::max(box[3 + a], x[a]);
  }
  const std::vector<double> boxes = domain_.all_gather(std::vector<double>(box.begin(), box.end()));
  std::vector<std::vector<std::uint32_t>> out(P);
  for (std::size_t q = 0; q < P; ++q) {
    const double* b = boxes.data() + 6 * q;
    bool overlap = q != std::size_t(rank());
    for (int a = 0; a < 3 && overlap; ++a) // this rank's box against q's grown by reach
      overlap = b[a] <= b[3 + a] && box[a] <= b[3 + a] + reach && box[3 + a] >= b[a] - reach;
    if (overlap)
      for (std::size_t i = domain_.own_begin(); i < domain_.own_end(); ++i) {
        const std::size_t w = kinematic_slot(i);
        if (lattice_.active(i) && px[w] >= b[0] - reach && px[w] <= b[3] + reach &&
            py[w] >= b[1] - reach && py[w] <= b[4] + reach && pz[w] >= b[2] - reach &&
            pz[w] <= b[5] + reach)
          out[q].push_back(std::uint32_t(i));
      }
  }
  // the candidates' indices, then 4 values each: position and micromodulus
  std::vector<std::vector<double>> xo(P);
  for (std::size_t q = 0; q < P; ++q)
    for (const std::size_t i : out[q]) {
      const std::size_t w = kinematic_slot(i);
      xo[q].insert(xo[q].end(), {px[w], py[w], pz[w], node_micromodulus(i)});
    }
  std::vector<std::uint32_t> in;
  for (const auto& from : domain_.exchange(out)) in.insert(in.end(), from.begin(), from.end());
  std::vector<double> xi;
  for (const auto& from : domain_.exchange(xo)) xi.insert(xi.end(), from.begin(), from.end());
  std::vector<std::uint32_t> cand(domain_.own_end() - domain_.own_begin());
  std::iota(cand.begin(), cand.end(), std::uint32_t(domain_.own_begin()));
  remote_micromodulus.clear();
  remote_position.clear();
  for (std::size_t n = 0; n < in.size(); ++n) {
    const std::uint32_t j = in[n];
    remote_position.insert(remote_position.end(), {xi[4 * n], xi[4 * n + 1], xi[4 * n + 2]});
    remote_micromodulus.emplace_back(j, xi[4 * n + 3]);
    cand.push_back(j);
  }
  std::sort(remote_micromodulus.begin(), remote_micromodulus.end()); // one owner per node
  return cand;
}

void System::build_contact_list() {
  const std::size_t N = size();
  ContactSearch in;
  in.nodes = N;
  in.bodies = lattice_.bodies().size();
  // a rank lists its own nodes' partners (the only ones its force and energy loops read)
  in.search_begin = domain_.own_begin();
  in.search_end = domain_.own_end();
  std::vector<std::uint32_t> candidates;
  std::vector<std::pair<std::uint32_t, double>> remote_c;
  std::vector<double> remote_x; // current positions of the candidates from other ranks
  if (distributed()) {
    candidates = contact_candidates(remote_c, remote_x);
    in.candidates = candidates.data();
    in.candidate_count = candidates.size();
  }
  // current positions: the searched nodes' from the window, the other candidates' as sent
  in.px = px.data(), in.py = py.data(), in.pz = pz.data();
  in.position_first = domain_.property_lo();
  in.other_p = remote_x.data();
  // reference positions: the rank's own (property window) and those of the candidates from
  // other ranks, held or recomputed (reference_position), in candidate order
  in.rx = rx.data(), in.ry = ry.data(), in.rz = rz.data();
  in.reference_first = domain_.property_lo();
  std::vector<double> orx, ory, orz;
  for (std::size_t s = domain_.own_end() - domain_.own_begin(); s < candidates.size(); ++s) {
    const auto r = reference_position(candidates[s]);
    orx.push_back(r[0]), ory.push_back(r[1]), orz.push_back(r[2]);
  }
  in.other_rx = orx.data(), in.other_ry = ory.data(), in.other_rz = orz.data();
  in.active = lattice_.active_flags();
  in.node_body = lattice_.body_flags();
  in.body_first = lattice_.body_first().data();
  in.body_n = lattice_.body_n().data();
  in.spacing = opt_.spacing;
  in.skin = opt_.contact.skin_factor * opt_.spacing;
  in.max_distance = opt_.contact.max_distance_factor * opt_.spacing;
  in.distance_factor = opt_.contact.distance_factor;
  in.horizon_factor = opt_.horizon_factor;
  in.max_perturbation = lattice_.max_perturbation();
  contact_.build(in);
  contact_k_.resize(contact_.j.size());
  // a partner's micromodulus: this rank's (property window) or the one its owner sent
  // (NaN: neither, which the candidate set rules out; checked below)
  auto partner_micromodulus = [&](std::size_t j) {
    if (domain_.in_property_window(j)) return node_micromodulus(j);
    const auto it = std::lower_bound(remote_c.begin(), remote_c.end(),
                                     std::pair<std::uint32_t, double>(std::uint32_t(j), -inf));
    return it != remote_c.end() && it->first == j ? it->second : NAN;
  };
  std::int64_t unknown = std::numeric_limits<std::int64_t>::max();
#pragma omp parallel for schedule(static) reduction(min : unknown)
  for (std::int64_t ii = std::int64_t(domain_.own_begin()); ii < std::int64_t(domain_.own_end());
       ++ii) {
    const std::size_t i = std::size_t(ii);
    const double ci = node_micromodulus(i);
    for (std::size_t p = contact_.begin(i); p < contact_.end(i); ++p) {
      const double cj = partner_micromodulus(contact_.j[p]);
      if (std::isnan(cj)) unknown = std::min(unknown, std::int64_t(contact_.j[p]));
      contact_k_[p] = ContactLaw::stiffness(
          opt_.contact.contact_factor, ci == cj ? ci : pair_stiffness(ci, cj), volume_, delta_);
    }
  }
  if (unknown != std::numeric_limits<std::int64_t>::max())
    throw std::logic_error("System contact list: partner " + std::to_string(unknown) +
                           " is neither in this rank's property window nor a contact candidate");
  if (distributed()) {
    // partners beyond the property window become ghosts (with those share_nodes keeps); every
    // candidate held here takes the position its owner just sent: a ghost's is new, and a node
    // of the property window beyond the halo is not exchanged each step (only once it is a
    // partner, from the next step on), so its slot may be old; then every pair's kinematic slot
    std::vector<std::uint32_t> g = domain_.shared_ghosts();
    for (auto j : contact_.j)
      if (!domain_.in_property_window(j)) g.push_back(j);
    std::sort(g.begin(), g.end());
    g.erase(std::unique(g.begin(), g.end()), g.end());
    domain_.set_ghosts(std::move(g), {&px, &py, &pz, &vx, &vy, &vz});
    const std::size_t own = domain_.own_end() - domain_.own_begin();
    for (std::size_t s = own; s < candidates.size(); ++s) {
      const std::size_t j = candidates[s];
      const auto& held = domain_.ghosts(); // (a halo node's: the value exchanged this step)
      if (!domain_.in_property_window(j) &&
          !std::binary_search(held.begin(), held.end(), std::uint32_t(j)))
        continue;
      const std::size_t w = kinematic_slot(j);
      const double* x = remote_x.data() + 3 * (s - own);
      px[w] = x[0], py[w] = x[1], pz[w] = x[2];
    }
  }
  contact_slot_.resize(contact_.j.size());
  for (std::size_t p = 0; p < contact_.j.size(); ++p)
    contact_slot_[p] = std::uint32_t(kinematic_slot(contact_.j[p]));
  const std::int64_t a = std::int64_t(kinematic_slot(domain_.own_begin())),
                     e = a + std::int64_t(domain_.own_end() - domain_.own_begin());
  bx_.assign(px.begin() + a, px.begin() + e);
  by_.assign(py.begin() + a, py.begin() + e);
  bz_.assign(pz.begin() + a, pz.begin() + e);
  ++contact_rebuilds_;
  build_exchange(); // the new partners' positions come every step
}

void System::compute_contact_forces() {
  // (the new list may pair a node with any node: under distribute() the candidates within
  // reach of this rank's nodes come from their owners, contact_candidates)
  if (contact_list_stale()) build_contact_list();
  const std::int64_t i0 = std::int64_t(domain_.own_begin()), i1 = std::int64_t(domain_.own_end());
  const std::int64_t s0 = i1 > i0 ? std::int64_t(kinematic_slot(std::size_t(i0))) : 0;
#pragma omp parallel for schedule(static)
  for (std::int64_t i = i0; i < i1; ++i) {
    double fx = 0., fy = 0., fz = 0.;
    const std::size_t wi = std::size_t(s0 + (i - i0)); // (consecutive own slots)
    for (std::size_t p = contact_.begin(std::size_t(i)); p < contact_.end(std::size_t(i)); ++p) {
      const std::size_t wj = contact_slot_[p];
      const double dx = px[wj] - px[wi], dy = py[wj] - py[wi], dz = pz[wj] - pz[wi];
      const double r2 = dx * dx + dy * dy + dz * dz, d = contact_.d[p];
      if (r2 >= d * d) continue;
      const double r = std::sqrt(r2);
      // repulsive: along -(x_j - x_i); coincident nodes get no force rather than a NaN
      const double coef =
          -contact_k_[p] * ContactLaw::penetration(d, r) / std::max(r, 1e-6 * opt_.spacing);
      fx += coef * dx;
      fy += coef * dy;
      fz += coef * dz;
    }
    if (fx != 0. || fy != 0. || fz != 0.) {
      const std::size_t w = std::size_t(i) - domain_.bond_lo();
      const double inv_rho = inv_density_[w];
      ax[w] += fx * inv_rho;
      ay[w] += fy * inv_rho;
      az[w] += fz * inv_rho;
    }
  }
}

} // namespace periscale::peridynamics

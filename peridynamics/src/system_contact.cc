// System's side of contact (contact.h): the Verlet list built over the ranks' candidates with
// each pair's stiffness (the pair rule) and partner slot; Contact tests staleness and adds the
// forces between nodes of different bodies or fragments (ContactLaw).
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
OwnNodes System::own_nodes() const {
  OwnNodes own;
  own.px = px.data(), own.py = py.data(), own.pz = pz.data();
  own.i0 = domain_.own_begin(), own.i1 = domain_.own_end();
  own.s0 = own.i1 > own.i0 ? kinematic_slot(own.i0) : 0;
  own.active = lattice_.active_flags();
  return own;
}

bool System::contact_list_stale() const {
  return contact_.stale(own_nodes(), opt_.contact.skin_factor * opt_.spacing, domain_);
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
  contact_.list.build(in);
  contact_.stiffness.resize(contact_.list.j.size());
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
    for (std::size_t p = contact_.list.begin(i); p < contact_.list.end(i); ++p) {
      const double cj = partner_micromodulus(contact_.list.j[p]);
      if (std::isnan(cj)) unknown = std::min(unknown, std::int64_t(contact_.list.j[p]));
      contact_.stiffness[p] = ContactLaw::stiffness(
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
    for (auto j : contact_.list.j)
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
  contact_.partner_slot.resize(contact_.list.j.size());
  for (std::size_t p = 0; p < contact_.list.j.size(); ++p)
    contact_.partner_slot[p] = std::uint32_t(kinematic_slot(contact_.list.j[p]));
  contact_.remember_positions(own_nodes());
  ++contact_.rebuilds;
  build_exchange(); // the new partners' positions come every step
}

void System::compute_contact_forces() {
  // (the new list may pair a node with any node: under distribute() the candidates within
  // reach of this rank's nodes come from their owners, contact_candidates)
  if (contact_list_stale()) build_contact_list();
  contact_.add_forces(own_nodes(), opt_.spacing, inv_density_.data(), domain_.bond_lo(), ax.data(),
                      ay.data(), az.data());
}

} // namespace periscale::peridynamics

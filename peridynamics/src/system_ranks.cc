// System's side of the domain decomposition: the halo exchange lists and messages, ghosts,
// share_nodes and the gathers for tests (docs/decomposition.md). The MPI calls are the Domain's.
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

// ---------------------------------------------------------------------------------------------
// Domain decomposition (system.h says how it works).
void System::distribute(MPI_Comm comm) {
  if (finalized_) throw std::logic_error("System::distribute must come before finalize()");
  domain_ = Domain(comm);
}

template <class T> std::vector<T> System::gathered_rows(const std::vector<T>& window) const {
  if (!distributed()) return window;
  const std::size_t K = lattice_.stencil().size(), N = size();
  std::vector<T> all(window.empty() ? 0 : K * N);
  for (std::size_t k = 0; k < K && !all.empty(); ++k) {
    std::copy_n(window.data() + bond_slot(own_begin_, k), own_end_ - own_begin_,
                all.data() + k * N + own_begin_);
    domain_.all_gather_nodes(all.data() + k * N);
  }
  return all;
}

std::vector<double> System::gathered_plastic_stretch() const {
  return gathered_rows(plastic_stretch);
}

std::vector<std::uint8_t> System::gathered_bond_state() const {
  require_bond_states("System::gathered_bond_state");
  return gathered_rows(bond_state);
}

void System::build_exchange() {
  if (!distributed()) return;
  // the nodes to receive, ascending (no per-node scratch: a list of the halo and the partners)
  const std::size_t W = halo_slabs_;
  std::vector<std::uint32_t> need;
  auto add = [&](std::size_t i) {
    if (i < own_begin_ || i >= own_end_) need.push_back(std::uint32_t(i));
  };
  for (std::size_t bi = 0; bi < lattice_.bodies().size();
       ++bi) { // halo slabs of every body held here
    const std::size_t s0 = slab_own_[2 * bi], s1 = slab_own_[2 * bi + 1];
    if (s0 >= s1) continue;
    const auto& b = lattice_.bodies()[bi];
    const std::size_t sl = b.n[1] * b.n[2], a = s0 > W ? s0 - W : 0, e = std::min(b.n[0], s1 + W);
    for (std::size_t i = b.first + a * sl; i < b.first + e * sl; ++i) add(i);
  }
  if (contact_.built()) // contact partners of this rank's nodes
    for (std::size_t i = own_begin_; i < own_end_; ++i)
      for (std::size_t p = contact_.begin(i); p < contact_.end(i); ++p) add(contact_.j[p]);
  std::sort(need.begin(), need.end());
  need.erase(std::unique(need.begin(), need.end()), need.end());
  const std::size_t P = std::size_t(ranks());
  recv_nodes_.assign(P, {});
  for (const std::uint32_t i : need) recv_nodes_[std::size_t(owner_of(i))].push_back(i);
  // each owner learns what to send
  send_nodes_ = domain_.exchange(recv_nodes_);
  recv_count_.assign(P, 0), send_count_.assign(P, 0);
  recv_slot_.clear(); // (every received node is held: window or ghost)
  std::size_t sent = 0;
  for (std::size_t q = 0; q < P; ++q) {
    recv_count_[q] = recv_nodes_[q].size(), send_count_[q] = send_nodes_[q].size();
    sent += send_count_[q];
    for (const std::uint32_t i : recv_nodes_[q])
      recv_slot_.push_back(std::uint32_t(kinematic_slot(i)));
  }
  recv_buf_.resize(3 * recv_slot_.size());
  send_buf_.resize(3 * sent);
}

void System::exchange_positions() {
  // halo and contact partners: packed x, y, z per node, one message per peer
  double* buf = send_buf_.data();
  for (const auto& snd : send_nodes_)
    for (const std::uint32_t i : snd) {
      const std::size_t w = kin(i);
      buf[0] = px[w], buf[1] = py[w], buf[2] = pz[w];
      buf += 3;
    }
  domain_.exchange_halo(recv_count_, recv_buf_.data(), send_count_, send_buf_.data(), 3);
  for (std::size_t n = 0; n < recv_slot_.size(); ++n) { // (rank after rank, as received)
    const std::size_t w = recv_slot_[n];
    px[w] = recv_buf_[3 * n];
    py[w] = recv_buf_[3 * n + 1];
    pz[w] = recv_buf_[3 * n + 2];
  }
}

std::array<std::vector<double>, 6> System::gathered_kinematics() const {
  std::array<std::vector<double>, 6> all;
  const std::vector<double>* mine[6] = {&px, &py, &pz, &vx, &vy, &vz};
  for (std::size_t a = 0; a < 6; ++a) {
    if (!distributed()) {
      all[a] = *mine[a];
      continue;
    }
    all[a].assign(size(), 0.);
    const std::size_t s = kin(own_begin_);
    std::copy_n(mine[a]->data() + s, own_end_ - own_begin_, all[a].data() + own_begin_);
    domain_.all_gather_nodes(all[a].data());
  }
  return all;
}

std::size_t System::ghost_slot(std::size_t i) const {
  const auto it = std::lower_bound(ghost_.begin(), ghost_.end(), std::uint32_t(i));
  if (it == ghost_.end() || *it != i)
    throw std::logic_error("System: rank " + std::to_string(rank()) +
                           " holds no position of node " + std::to_string(i) +
                           " (neither in its property window [" + std::to_string(property_lo_) +
                           ", " + std::to_string(property_lo_ + property_stride_) +
                           ") nor a ghost: share_nodes makes one)");
  return property_stride_ + std::size_t(it - ghost_.begin());
}

void System::set_ghosts(std::vector<std::uint32_t> g) {
  if (g == ghost_) return;
  const std::size_t W = property_stride_;
  for (auto* v : {&px, &py, &pz, &vx, &vy, &vz}) {
    const std::vector<double> old(v->begin() + std::ptrdiff_t(W), v->end());
    v->resize(W + g.size());
    for (std::size_t q = 0; q < g.size(); ++q) {
      const auto it = std::lower_bound(ghost_.begin(), ghost_.end(), g[q]);
      (*v)[W + q] = it != ghost_.end() && *it == g[q] ? old[std::size_t(it - ghost_.begin())] : NAN;
    }
  }
  ghost_ = std::move(g);
}

void System::share_nodes(const std::vector<std::size_t>& nodes) {
  if (!distributed() || nodes.empty()) return;
  // a listed node beyond the window becomes a ghost, for good (the slots of the exchange and
  // the contact pairs move with the new ghost set)
  std::vector<std::uint32_t> add;
  for (auto i : nodes)
    if (!in_property_window(i) &&
        !std::binary_search(shared_ghost_.begin(), shared_ghost_.end(), std::uint32_t(i)))
      add.push_back(std::uint32_t(i));
  if (!add.empty()) {
    shared_ghost_.insert(shared_ghost_.end(), add.begin(), add.end());
    std::sort(shared_ghost_.begin(), shared_ghost_.end());
    shared_ghost_.erase(std::unique(shared_ghost_.begin(), shared_ghost_.end()),
                        shared_ghost_.end());
    std::vector<std::uint32_t> g;
    std::set_union(ghost_.begin(), ghost_.end(), shared_ghost_.begin(), shared_ghost_.end(),
                   std::back_inserter(g));
    set_ghosts(std::move(g));
    // the ghosts behind the window moved: the pairs' and the received nodes' slots with them
    // (local: the exchange itself is unchanged)
    for (std::size_t p = 0; p < contact_.j.size(); ++p)
      contact_slot_[p] = std::uint32_t(kinematic_slot(contact_.j[p]));
    recv_slot_.clear();
    for (const auto& r : recv_nodes_)
      for (auto j : r) recv_slot_.push_back(std::uint32_t(kinematic_slot(j)));
  }
  // each owner's listed nodes in list order, 6 values each, gathered in rank order
  const std::size_t P = std::size_t(ranks());
  std::vector<int> count(P, 0), offset(P, 0);
  for (auto i : nodes) count[std::size_t(owner_of(i))] += 6;
  for (std::size_t q = 1; q < P; ++q) offset[q] = offset[q - 1] + count[q - 1];
  std::vector<double> mine;
  for (auto i : nodes)
    if (i >= own_begin_ && i < own_end_) {
      const std::size_t s = kin(i);
      mine.insert(mine.end(), {px[s], py[s], pz[s], vx[s], vy[s], vz[s]});
    }
  const std::vector<double> all = domain_.all_gather(mine);
  std::vector<int> at = offset;
  for (auto i : nodes) {
    int& o = at[std::size_t(owner_of(i))];
    const double* v = all.data() + o;
    o += 6;
    const std::size_t s = kinematic_slot(i);
    px[s] = v[0], py[s] = v[1], pz[s] = v[2], vx[s] = v[3], vy[s] = v[4], vz[s] = v[5];
  }
}

} // namespace periscale::peridynamics

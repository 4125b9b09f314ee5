// System's side of the domain decomposition: which nodes the halo needs, and the gathers for
// tests (docs/decomposition.md). Where nodes live, the messages and the MPI calls are the
// Domain's.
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
  domain_.set_communicator(comm);
}

template <class T>
std::vector<T> System::gathered_rows(const std::vector<T>& window, std::size_t K) const {
  if (!distributed()) return window;
  const std::size_t N = size();
  std::vector<T> all(window.empty() ? 0 : K * N);
  for (std::size_t k = 0; k < K && !all.empty(); ++k) {
    std::copy_n(window.data() + bond_slot(domain_.own_begin(), k),
                domain_.own_end() - domain_.own_begin(), all.data() + k * N + domain_.own_begin());
    domain_.all_gather_nodes(all.data() + k * N);
  }
  return all;
}

std::vector<double> System::gathered_plastic_stretch() const {
  return gathered_rows(plastic_stretch, lattice_.stencil().size() / 2); // once per bond
}

std::vector<std::uint8_t> System::gathered_bond_state() const {
  require_bond_states("System::gathered_bond_state");
  return gathered_rows(bond_state, lattice_.stencil().size());
}

void System::build_exchange() {
  if (!distributed()) return;
  // the nodes to receive, ascending (no per-node scratch: a list of the halo and the partners)
  const std::size_t W = domain_.halo_slabs();
  std::vector<std::uint32_t> need;
  auto add = [&](std::size_t i) {
    if (i < domain_.own_begin() || i >= domain_.own_end()) need.push_back(std::uint32_t(i));
  };
  for (std::size_t bi = 0; bi < lattice_.bodies().size();
       ++bi) { // halo slabs of every body held here
    const std::size_t s0 = domain_.owned_slabs()[2 * bi], s1 = domain_.owned_slabs()[2 * bi + 1];
    if (s0 >= s1) continue;
    const auto& b = lattice_.bodies()[bi];
    const std::size_t sl = b.n[1] * b.n[2], a = s0 > W ? s0 - W : 0, e = std::min(b.n[0], s1 + W);
    for (std::size_t i = b.first + a * sl; i < b.first + e * sl; ++i) add(i);
  }
  if (contact_.built()) // contact partners of this rank's nodes
    for (std::size_t i = domain_.own_begin(); i < domain_.own_end(); ++i)
      for (std::size_t p = contact_.list.begin(i); p < contact_.list.end(i); ++p)
        add(contact_.list.j[p]);
  std::sort(need.begin(), need.end());
  need.erase(std::unique(need.begin(), need.end()), need.end());
  domain_.plan_halo(need);
}

void System::exchange_positions() {
  domain_.exchange_positions(px.data(), py.data(), pz.data());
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
    const std::size_t s = kinematic_slot(domain_.own_begin());
    std::copy_n(mine[a]->data() + s, domain_.own_end() - domain_.own_begin(),
                all[a].data() + domain_.own_begin());
    domain_.all_gather_nodes(all[a].data());
  }
  return all;
}

void System::share_nodes(const std::vector<std::size_t>& nodes) {
  if (!distributed() || nodes.empty()) return;
  // the ghosts behind the window moved: the contact pairs' slots with them
  if (domain_.share_nodes(nodes, {&px, &py, &pz, &vx, &vy, &vz}))
    for (std::size_t p = 0; p < contact_.list.j.size(); ++p)
      contact_.partner_slot[p] = std::uint32_t(kinematic_slot(contact_.list.j[p]));
}

} // namespace periscale::peridynamics

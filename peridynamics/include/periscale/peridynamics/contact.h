#pragma once
// The short-range contact of one rank's nodes (Silling & Askari 2005, Sec. 6; ContactLaw in
// bond_models.h): the Verlet list (contact_list.h), each pair's spring stiffness and its
// partner's kinematic slot, and the own nodes' positions at the last build; the staleness test
// and the repulsive forces. System builds it (system_contact.cc: the candidates over the ranks,
// the pair stiffness rule) and calls these each step.
#include "periscale/peridynamics/contact_list.h"
#include "periscale/peridynamics/domain.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace periscale::peridynamics {

// The own nodes [i0, i1) in the kinematic arrays: node i at slot s0 + (i - i0) (their slots are
// consecutive, Domain::slot); `active` is every node's flag.
struct OwnNodes {
  const double *px = nullptr, *py = nullptr, *pz = nullptr;
  std::size_t i0 = 0, i1 = 0, s0 = 0;
  const std::uint8_t* active = nullptr;
};

class Contact {
public:
  ContactList list;                        // pairs of the own nodes
  std::vector<double> stiffness;           // each pair's spring constant (ContactLaw::stiffness)
  std::vector<std::uint32_t> partner_slot; // each pair's partner in the kinematic arrays
  std::size_t rebuilds = 0;

  bool built() const { return list.built(); }
  std::size_t pairs() const { return list.j.size(); }
  // after a build: the own nodes' positions, the reference of the staleness test
  void remember_positions(const OwnNodes& own);
  // Whether some pair may have changed status since the build: true when two own nodes' moves
  // relative to the centre of all the moves' bounding box can add up to the skin (skin [m]).
  // Collective (exact min, max and any over the ranks: every rank decides alike).
  bool stale(const OwnNodes& own, double skin, const Domain& domain) const;
  // Adds the repulsive forces to the accelerations of the own nodes (a, inv_density over the
  // bond window from bond_lo); spacing: the floor of the distance in the force's direction.
  void add_forces(const OwnNodes& own, double spacing, const double* inv_density,
                  std::size_t bond_lo, double* ax, double* ay, double* az) const;

private:
  std::vector<double> bx_, by_, bz_; // own nodes' positions at the last build
};

} // namespace periscale::peridynamics

// System's boundary conditions (boundary_conditions.h): their nodes selected at finalize, the
// reactions and the work summed over the ranks in node order (the one-rank value on any rank
// count).
#include "periscale/peridynamics/system.h"

#include "periscale/core/errors.h"

#include <stdexcept>

namespace periscale::peridynamics {

void System::add_boundary(const PrescribedMotion& c) {
  if (finalized_) throw std::logic_error("add_boundary after finalize()");
  if (c.body >= int(lattice_.bodies().size()))
    throw InvalidParameter(c.name + "/body", std::to_string(c.body),
                           "-1 (every body) or a body index < " +
                               std::to_string(lattice_.bodies().size()));
  boundaries_.add(c);
}

Boundaries::Arrays System::boundary_arrays() {
  return {px.data(), py.data(), pz.data(), vx.data(), vy.data(),
          vz.data(), ax.data(), ay.data(), az.data()};
}

void System::select_boundary_nodes() {
  const auto& conditions = boundaries_.conditions();
  const std::size_t twice = boundaries_.select(
      domain_.own_begin(), domain_.own_end(),
      [&](std::size_t c, std::size_t i) {
        const PrescribedMotion& bc = conditions[c];
        return lattice_.active(i) && (bc.body < 0 || body_of(i) == bc.body) &&
               contains(bc.region, lattice_.reference_position(i));
      },
      [&](std::size_t i) { return kinematic_slot(i); },
      [&](std::size_t i) { return i - domain_.bond_lo(); },
      [&](std::size_t i) { return node_mass(i); });
  if (domain_.any(twice != SIZE_MAX))
    throw InvalidParameter("boundary conditions", "overlapping regions",
                           "conditions that constrain different components where their regions "
                           "share nodes",
                           twice != SIZE_MAX ? "node " + std::to_string(twice) : "");
  const auto counts = boundary_node_counts();
  for (std::size_t c = 0; c < counts.size(); ++c)
    if (counts[c] == 0)
      throw InvalidParameter(
          conditions[c].name + "/region", "(selects no node)",
          "a region that holds at least one node" +
              std::string(conditions[c].body >= 0
                              ? " of body " +
                                    lattice_.bodies()[std::size_t(conditions[c].body)].name
                              : ""));
  // the prescribed velocity from the start
  for (const auto& e : boundaries_.entries()) {
    const PrescribedMotion& c = conditions[e.condition];
    double* v[3] = {vx.data(), vy.data(), vz.data()};
    for (int a = 0; a < 3; ++a)
      if (c.constrained[std::size_t(a)]) v[a][e.slot] = c.velocity(a, time_);
  }
}

std::vector<std::size_t> System::boundary_node_counts() const {
  const std::size_t n = boundaries_.conditions().size();
  std::vector<double> acc(n, 0.);
  sum_along_ranks(acc.data(), int(n), [&](double* a) {
    for (const auto& e : boundaries_.entries()) a[e.condition] += 1.;
  });
  std::vector<std::size_t> counts;
  for (double x : acc) counts.push_back(std::size_t(x));
  return counts;
}

std::vector<std::array<double, 3>> System::boundary_reactions() const {
  const std::size_t n = boundaries_.conditions().size();
  std::vector<double> acc(3 * n, 0.);
  sum_along_ranks(acc.data(), int(3 * n), [&](double* a) {
    for (const auto& e : boundaries_.entries())
      for (std::size_t q = 0; q < 3; ++q) a[3 * e.condition + q] += e.reaction[q];
  });
  std::vector<std::array<double, 3>> r(n);
  for (std::size_t c = 0; c < n; ++c) r[c] = {acc[3 * c], acc[3 * c + 1], acc[3 * c + 2]};
  return r;
}

double System::boundary_work() const {
  if (boundaries_.empty() && loads_.empty()) return 0.;
  double w = 0.;
  sum_along_ranks(&w, 1, [&](double* a) {
    for (const auto& e : boundaries_.entries()) *a += e.work[0] + e.work[1] + e.work[2];
    for (const auto& e : loads_.entries()) *a += e.work;
  });
  return w;
}

void System::add_load(const AppliedLoad& l) {
  if (finalized_) throw std::logic_error("add_load after finalize()");
  if (l.body >= int(lattice_.bodies().size()))
    throw InvalidParameter(l.name + "/body", std::to_string(l.body),
                           "-1 (every body) or a body index < " +
                               std::to_string(lattice_.bodies().size()));
  loads_.add(l);
}

void System::select_load_nodes() {
  const auto& loads = loads_.loads();
  loads_.select(
      domain_.own_begin(), domain_.own_end(),
      [&](std::size_t l, std::size_t i) {
        return lattice_.active(i) && (loads[l].body < 0 || body_of(i) == loads[l].body) &&
               contains(loads[l].region, lattice_.reference_position(i));
      },
      [&](std::size_t i) { return kinematic_slot(i); },
      [&](std::size_t i) { return i - domain_.bond_lo(); },
      [&](std::size_t i) { return node_mass(i); });
  const auto counts = load_node_counts();
  for (std::size_t l = 0; l < counts.size(); ++l)
    if (counts[l] == 0)
      throw InvalidParameter(loads[l].name + "/region", "(selects no node)",
                             "a region that holds at least one node");
}

std::vector<std::size_t> System::load_node_counts() const {
  const std::size_t n = loads_.loads().size();
  std::vector<double> acc(n, 0.);
  sum_along_ranks(acc.data(), int(n), [&](double* a) {
    for (const auto& e : loads_.entries()) a[e.load] += 1.;
  });
  std::vector<std::size_t> counts;
  for (double x : acc) counts.push_back(std::size_t(x));
  return counts;
}

} // namespace periscale::peridynamics

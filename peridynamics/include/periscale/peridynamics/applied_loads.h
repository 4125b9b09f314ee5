#pragma once
// Applied loads on regions of nodes: a traction on a face [Pa] (each selected node of the face
// layer carries value x h^2, its share of the face) or a body force density [N/m^3] (each node
// value x h^3), times a time function. Loads (the room System composes) selects each load's
// nodes at finalize, adds F(t) / m to their accelerations whenever the forces are computed, and
// accumulates the work the load does (trapezoidal in time over each step's displacement), so
// that total energy - initial = work of the prescribed motions and loads - dissipation.
#include "periscale/peridynamics/boundary_conditions.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace periscale::peridynamics {

enum class LoadKind { traction, body_force };

struct AppliedLoad {
  std::string name = "load";
  Shape region;  // the nodes whose reference position lies in it ...
  int body = -1; // ... of this body (-1: of every body)
  LoadKind kind = LoadKind::body_force;
  std::array<double, 3> value{0., 0., 0.}; // traction [Pa] or body force density [N/m^3]
  TimeFunction time_function;
  // force on one selected node at time t, component a [N] (h: the lattice spacing)
  double node_force(int a, double t, double h) const;
  void validate(const std::string& where) const;
};

class Loads {
public:
  struct Entry {
    std::size_t node = 0, slot = 0, accel = 0; // node index, kinematic slot, bond-window index
    std::uint32_t load = 0;
    double inverse_mass = 0.;             // [1/kg]
    std::array<double, 3> x0{0., 0., 0.}; // position at the start of the step [m]
    double work = 0.;                     // work on the node since t = 0 [J]
  };

  void add(const AppliedLoad& l); // validates it
  bool empty() const { return loads_.empty(); }
  const std::vector<AppliedLoad>& loads() const { return loads_; }
  const std::vector<Entry>& entries() const { return entries_; }
  std::vector<Entry>& entries() { return entries_; }

  // This rank's loaded nodes in [own_begin, own_end), one entry per (node, load) in node order.
  template <class Inside, class Slot, class Accel, class Mass>
  void select(std::size_t own_begin, std::size_t own_end, Inside&& inside, Slot&& slot,
              Accel&& accel, Mass&& mass) {
    entries_.clear();
    for (std::size_t i = own_begin; i < own_end; ++i)
      for (std::size_t l = 0; l < loads_.size(); ++l) {
        if (!inside(l, i)) continue;
        Entry e;
        e.node = i;
        e.slot = slot(i);
        e.accel = accel(i);
        e.load = std::uint32_t(l);
        e.inverse_mass = 1. / mass(i);
        entries_.push_back(e);
      }
  }

  // a += F(t) / m on every loaded node (after the internal forces)
  void add_accelerations(double t, double h, double* ax, double* ay, double* az) const;
  // Before the drift: the positions the step starts from; after the step (t0 -> t1): the work
  // 1/2 (F(t0) + F(t1)) . (x1 - x0) of each node.
  void save_start(const double* px, const double* py, const double* pz);
  void finish_step(const double* px, const double* py, const double* pz, double t0, double t1,
                   double h);

private:
  std::vector<AppliedLoad> loads_;
  std::vector<Entry> entries_;
};

} // namespace periscale::peridynamics

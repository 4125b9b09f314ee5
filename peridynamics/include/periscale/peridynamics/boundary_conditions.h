#pragma once
// Boundary conditions on regions of nodes: a prescribed velocity or displacement per component
// with a time function (constant, ramp, tabulated), a fixed support being a zero velocity on
// every component. Boundaries (the room System composes) selects each condition's nodes at
// finalize, imposes it in every step (velocity Verlet: the half-step velocity carries the node
// exactly along the prescribed displacement), and records the force each condition applies on
// the body (the reaction: the load-time curve a laboratory reports) and the work it does, so
// that the energy balance of a loaded specimen closes: total energy - initial = boundary work
// - what fracture and plasticity dissipate.
#include "periscale/peridynamics/shape.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace periscale::peridynamics {

enum class TimeFunctionKind { constant, ramp, table };

// f(t), dimensionless: constant 1; ramp 0 before t0, linear to 1 at t1, 1 after; table
// piecewise linear through (times, values), held at the end values outside.
struct TimeFunction {
  TimeFunctionKind kind = TimeFunctionKind::constant;
  double t0 = 0., t1 = 0.;           // ramp [s]
  std::vector<double> times, values; // table: times [s] strictly increasing
  double value(double t) const;
  double rate(double t) const;     // df/dt [1/s] (the right derivative at a kink)
  double integral(double t) const; // int_0^t f [s]
  void validate(const std::string& where) const;
};

enum class PrescribedKind { velocity, displacement };

struct PrescribedMotion {
  std::string name = "boundary";
  Shape region;  // the nodes whose reference position lies in it ...
  int body = -1; // ... of this body (-1: of every body)
  PrescribedKind kind = PrescribedKind::velocity;
  std::array<bool, 3> constrained{true, true, true}; // per component; the others stay free
  // velocity [m/s] or displacement from the reference position [m], each times f(t)
  std::array<double, 3> value{0., 0., 0.};
  TimeFunction time_function;
  // prescribed displacement (kind displacement) or its time integral (velocity) at time t,
  // component a [m]
  double displacement(int a, double t) const;
  // prescribed velocity at time t, component a [m/s]
  double velocity(int a, double t) const;
  void validate(const std::string& where) const;
};

// The conditions of one System and the state they keep per constrained node of this rank (in
// node order): where it is held, its mass, and per step its saved kinematics, the reaction on
// it and the work done on it so far.
class Boundaries {
public:
  // Pointers to the per-node arrays of System: positions and velocities by kinematic slot,
  // accelerations by bond-window index.
  struct Arrays {
    double *px, *py, *pz, *vx, *vy, *vz;
    const double *ax, *ay, *az;
  };
  struct Entry {
    std::size_t node = 0, slot = 0, accel = 0; // node index, kinematic slot, bond-window index
    std::uint32_t condition = 0;
    double mass = 0.;                           // [kg]
    std::array<double, 3> x0{}, v0{}, a0{};     // at the start of the step
    std::array<double, 3> reaction{0., 0., 0.}; // force the condition applies, last step [N]
    std::array<double, 3> work{0., 0., 0.};     // per component: work on the node since t = 0 [J]
  };

  void add(const PrescribedMotion& c); // validates it
  bool empty() const { return conditions_.empty(); }
  const std::vector<PrescribedMotion>& conditions() const { return conditions_; }
  const std::vector<Entry>& entries() const { return entries_; }
  std::vector<Entry>& entries() { return entries_; }

  // This rank's constrained nodes in [own_begin, own_end), one entry per (node, condition) in
  // node order: inside(c, i) says whether node i belongs to condition c; a node may be under
  // several conditions on different components (a roller and a push), never two on one
  // component: returns the first such node, or SIZE_MAX. slot(i), accel(i), mass(i) as above.
  template <class Inside, class Slot, class Accel, class Mass>
  std::size_t select(std::size_t own_begin, std::size_t own_end, Inside&& inside, Slot&& slot,
                     Accel&& accel, Mass&& mass) {
    entries_.clear();
    for (std::size_t i = own_begin; i < own_end; ++i) {
      std::array<bool, 3> taken{false, false, false};
      for (std::size_t c = 0; c < conditions_.size(); ++c) {
        if (!inside(c, i)) continue;
        for (std::size_t a = 0; a < 3; ++a) {
          if (conditions_[c].constrained[a] && taken[a]) return i;
          taken[a] = taken[a] || conditions_[c].constrained[a];
        }
        Entry e;
        e.node = i;
        e.slot = slot(i);
        e.accel = accel(i);
        e.condition = std::uint32_t(c);
        e.mass = mass(i);
        entries_.push_back(e);
      }
    }
    return SIZE_MAX;
  }
  std::size_t count(std::size_t condition) const;

  // The three hooks of one velocity-Verlet step from t0 to t1 = t0 + dt (t1 as System counts
  // it, step x dt, so that the prescribed displacements telescope exactly).
  void save_start(const Arrays& k); // before the first half kick
  void impose_half_step(const Arrays& k, double t0, double t1, double dt); // after the drift
  void finish_step(const Arrays& k, double t0, double t1, double dt);      // after the 2nd kick

private:
  std::vector<PrescribedMotion> conditions_;
  std::vector<Entry> entries_;
};

} // namespace periscale::peridynamics

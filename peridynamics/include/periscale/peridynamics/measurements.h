#pragma once
// Measurements on a running System: Lagrangian tracers, the paper's wave-speed procedure
// (first-motion times against position, Fig. 8 lower left), the Hugoniot impedance match of
// eq. (34), fragments (connected components over intact bonds) and spall.
#include "periscale/peridynamics/system.h"

#include <cmath>
#include <vector>

namespace periscale::peridynamics {

class Tracers {
public:
  Tracers() = default;
  Tracers(const System& s, std::vector<std::size_t> nodes);
  void record(const System& s); // time, position, velocity of every tracer
  const std::vector<std::size_t>& nodes() const { return nodes_; }
  std::size_t samples() const { return t_.size(); }
  const std::vector<double>& times() const { return t_; }
  // x-position and velocity components of tracer q at sample n
  double x(std::size_t n, std::size_t q) const { return data_[(n * nodes_.size() + q) * 4 + 0]; }
  double vx(std::size_t n, std::size_t q) const { return data_[(n * nodes_.size() + q) * 4 + 1]; }
  double speed(std::size_t n, std::size_t q) const {
    return data_[(n * nodes_.size() + q) * 4 + 3];
  }
  double reference_x(std::size_t q) const { return x0_[q]; }
  // First time the tracer's speed exceeds `threshold` [m/s]; NaN if never.
  double arrival_time(std::size_t q, double threshold) const;
  void restore(std::vector<double> t, std::vector<double> data) {
    t_ = std::move(t);
    data_ = std::move(data);
  }
  const std::vector<double>& raw() const { return data_; }

private:
  std::vector<std::size_t> nodes_;
  std::vector<double> x0_, t_, data_; // data: per sample, per tracer: x, vx, |v_perp|, |v|
};

struct WaveSpeedFit {
  double speed = NAN, stderr = NAN, intercept = NAN; // x = intercept + speed * t
  double slope = NAN;    // the least-squares slope, also when no wave is detected
  bool detected = false; // a wave: >= 3 arrivals and slope > 0 by more than 3 std errors
  std::size_t points = 0;
  std::vector<double> x, t; // the points used
};
// Least-squares line x(t) through the arrival times of the tracers whose reference x lies in
// [x_from, x_to] (the part after the initial rise); standard error from the residuals and from
// the sampling interval of the arrival times (the tracers' largest, an arrival is known to
// within one), in quadrature; detection uses the residuals' error alone. Without
// a wave (no first motion, motion that does not travel, arrivals from round-off) speed is NaN
// ("no wave detected"): a negative or insignificant slope is never reported as a speed.
WaveSpeedFit fit_wave_speed(const Tracers& tr, double threshold, double x_from, double x_to);
// The same line through given (reference x, arrival time) points; NaN times are left out.
// time_resolution [s]: the interval within which each arrival time is known (0: exact).
WaveSpeedFit fit_arrivals(const std::vector<double>& x, const std::vector<double>& t, double x_from,
                          double x_to, double time_resolution = 0.);

// Mass-weighted mean x-velocity of every x-slab (cross-section) of a body [m/s], the slab's
// x-momentum over its mass (active nodes; NaN for a slab without any). Collective under a
// domain decomposition: a slab is owned whole, so each slab's sum comes from one rank in the
// one-rank order, and the result is the same on every rank and for every rank count.
std::vector<double> section_velocity_x(const System& s, int body);

// Arrival of the bulk of the compressive front: the first time each cross-section's mean
// x-velocity (section_velocity_x) exceeds a threshold. Unlike the first motion of one
// centre-line node, it is a momentum average over the cross-section: a strong-shock front
// carried by contacts between broken-up nodes (4000 m/s: nodes bounce at up to 1.3x the impact
// speed) moves single nodes early and chaotically, but not a section's momentum.
class SectionArrivals {
public:
  SectionArrivals() = default;
  SectionArrivals(const System& s, int body, double threshold); // threshold [m/s]
  void record(const System& s); // collective; stops summing slabs that have arrived
  const std::vector<double>& reference_x() const { return x0_; }
  const std::vector<double>& times() const { return t_; } // [s], NaN: not yet
  double threshold() const { return threshold_; }
  void restore(std::vector<double> t) { t_ = std::move(t); }

private:
  int body_ = -1;
  double threshold_ = 0.;
  std::vector<double> x0_, t_;
};

// Linear Hugoniot U = c0 + s u (shock speed against particle speed).
struct Hugoniot {
  double density, c0, s;
};
Hugoniot westerly_granite_hugoniot(); // eq. (34): 2.10 km/s + 1.63 u_p, rho 2627
Hugoniot steel_4340_hugoniot();       // Steinberg (1996): rho 7850, c0 4.578 km/s, s 1.33
// Particle speed u_p in the target after a symmetric planar impact at speed V: equal pressure
// rho_t (c0_t + s_t u) u = rho_i (c0_i + s_i (V - u)) (V - u), solved by bisection.
double impedance_match_particle_speed(const Hugoniot& impactor, const Hugoniot& target, double V);

struct Fragment {
  std::size_t nodes = 0;
  double mass = 0.;
  std::array<double, 3> centroid{}, velocity{}; // mass-weighted [m], [m/s]
  int body = -1;
  bool touches_rear_face = false;
};
// Connected components over intact bonds (union-find), largest first. `rear_x`: nodes whose
// reference x >= rear_x belong to the rear face. Collective under a domain decomposition, from
// each rank's own nodes (per-piece sums passed along the ranks; the one-rank values bit for bit,
// nothing per node gathered).
std::vector<Fragment> find_fragments(const System& s, double rear_x);
// Spall: a fragment of the target body other than the largest one, touching the rear face,
// with at least `min_mass_fraction` of the body's mass.
bool spalled(const std::vector<Fragment>& fragments, int target_body, double body_mass,
             double min_mass_fraction = 1e-3);

// Component label (smallest node index of its component over intact bonds) of every node;
// SIZE_MAX for inactive nodes. Collective under a domain decomposition: owned_fragment_labels
// gives the rank's own nodes' (node i at [i - owned_nodes()[0]]), fragment_labels gathers them.
std::vector<std::size_t> fragment_labels(const System& s);
std::vector<std::size_t> owned_fragment_labels(const System& s);

// Spall relative to the initial state, for bodies that start in pieces (a joint cuts the column
// in two): a piece of the target body that touches the rear face (reference x >= rear_x), has
// at least `min_mass_fraction` of the body's mass, and has broken away from the piece it
// belonged to at t = 0 (it is not the largest of the pieces that piece became).
struct SpallResult {
  bool spalled = false;
  std::size_t pieces = 0;  // spalled pieces
  double mass = 0.;        // their total mass [kg]
  double velocity_x = NAN; // their mass-weighted mean x-velocity [m/s]
};
// `initial_labels`: every node's (fragment_labels) or this rank's own nodes'
// (owned_fragment_labels: what run_impact keeps); any other length is refused. Collective under a
// domain decomposition, from each rank's own nodes, like find_fragments.
SpallResult detect_spall(const System& s, const std::vector<std::size_t>& initial_labels,
                         int target_body, double rear_x, double min_mass_fraction = 1e-3);

// Spall as the paper's figures show it (Figs. 8, 9, 12): high-speed rear-end ejection. Among the
// target body's nodes whose reference x lies in the rear `rear_fraction` of its length, those
// faster than the body's median speed plus `speed_excess` [m/s] (Sec. 6.2: spall leaves above
// 99 m/s while most of the column moves at 20-30 m/s at 100 m/s impact).
struct RearEjection {
  double time = NAN;         // [s]
  double bulk_speed = NAN;   // median node speed of the body [m/s]
  double mass_fraction = 0.; // fast rear mass / body mass
  double mean_speed = NAN;   // mass-weighted speed of the fast rear nodes [m/s]
  bool ejecting(double min_mass_fraction = 1e-3) const {
    return mass_fraction >= min_mass_fraction;
  }
};
// Collective under a domain decomposition, from each rank's own nodes (nothing gathered; the
// one-rank values bit for bit).
RearEjection rear_ejection(const System& s, int target_body, double rear_fraction,
                           double speed_excess);

// Spall by a damage plane: the rear-most lattice slab (x = const) of the target body in its rear
// half whose mean damage (run_impact passes the damage added since t = 0) is at least
// `damage_threshold`, with the material behind it moving away
// from the material ahead of it (mean x-velocity behind > ahead).
struct DamagePlane {
  bool found = false;
  double x = NAN;             // reference x of the plane [m]
  double thickness = NAN;     // from the plane to the rear face [m]
  double damage = NAN;        // mean damage of that slab
  double opening_speed = NAN; // mean vx behind - mean vx ahead [m/s]
};
// Collective under a domain decomposition: each rank sums its own slabs (a slab is owned whole),
// so it needs current velocities and damage of its own nodes only. `damage`: every node's
// (System::damage) or this rank's own nodes' (System::owned_damage, node i at
// [i - owned_nodes()[0]]: nothing gathered); any other length is refused.
DamagePlane damage_plane(const System& s, const std::vector<double>& damage, int target_body,
                         double damage_threshold);

} // namespace periscale::peridynamics

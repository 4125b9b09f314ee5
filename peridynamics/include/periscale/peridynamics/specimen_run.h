#pragma once
// One run of a user-defined problem (a specimen of any shape under boundary conditions, bodies
// with initial velocities, pre-cracks): the library driver behind the `impact` workflow's
// `problem` section. It builds the bodies, lets the caller prepare the heterogeneity, cuts the
// pre-cracks, applies the boundary conditions, steps to the end time (an integer number of
// steps lands on it) and records what a laboratory or a simulation paper reports: the reaction
// force and prescribed displacement of every boundary region (the load-time curve), point probes
// (displacement and velocity), plane probes (mass-weighted mean velocity of the nodes within h/2
// of the plane), the mean damage and broken-bond count of every body, energies with the
// boundary work, and at the output times the positions of the broken bonds (the crack).
// Checkpoints and the domain decomposition work as for run_impact (ImpactControl).
#include "periscale/peridynamics/impact_run.h"

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace periscale::peridynamics {

struct PointProbe {
  std::string name = "point";
  std::array<double, 3> point{0., 0., 0.}; // reference position [m]; the nearest node is probed
};

struct PlaneProbe {
  std::string name = "plane";
  std::array<double, 3> point{0., 0., 0.};  // a point on the plane [m]
  std::array<double, 3> normal{1., 0., 0.}; // (normalised on use)
  int body = -1;                            // only this body's nodes (-1: every body)
};

// A pre-crack: every bond through the slab |s| < thickness / 2 about the plane (0: the bonds
// crossing the plane), within `extent` (a shape, e.g. a thin box: a rectangular crack; empty:
// the whole plane) of `body` (-1: every body). Open (bond_broken: contact only) or closed
// (bond_cut: carries compression).
struct PreCrack {
  std::string name = "crack";
  std::array<double, 3> point{0., 0., 0.}, normal{1., 0., 0.};
  double thickness = 0.; // [m]
  int body = -1;
  bool closed = false;
  std::optional<Shape> extent = std::nullopt;
};

struct SpecimenProblem {
  std::vector<BodySpec> bodies;
  std::vector<PrescribedMotion> boundaries;
  std::vector<AppliedLoad> loads; // tractions and body forces
  std::vector<PreCrack> cracks;
  std::vector<PointProbe> points;
  std::vector<PlaneProbe> planes;
  SolverOptions options;
  double end_time = 1e-5;            // [s]
  std::size_t history_samples = 500; // probes and reactions on this many equal intervals
  std::vector<double> field_times;   // crack snapshots (and the observer's field hook) [s]
  // Stop as unstable when total energy - boundary work exceeds the larger of the initial
  // energy and the boundary work's magnitude by this fraction.
  double max_energy_growth = 0.02;
  std::size_t energy_interval = 100; // steps between energy samples
  void validate() const;
};

struct SpecimenResult {
  std::vector<double> times; // [s] of the history samples (0 first)
  // per sample, per boundary condition: reaction force on the body, x, y, z [N] (the force
  // the condition applies over the step that ends at the sample)
  std::vector<double> reactions;
  // per sample, per boundary condition: prescribed displacement x, y, z [m] (NaN: free)
  std::vector<double> boundary_displacement;
  // per sample, per point probe: displacement x, y, z [m], velocity x, y, z [m/s]
  std::vector<double> point_data;
  std::vector<std::size_t> point_nodes;
  // per sample, per plane probe: mass-weighted mean velocity x, y, z [m/s]
  std::vector<double> plane_velocity;
  std::vector<std::size_t> plane_nodes; // per plane probe: its node count
  // per sample, per body: mean damage [-] and broken half-bonds (as doubles; open pre-cracks
  // included, closed ones are bond_cut)
  std::vector<double> body_damage, body_broken;
  std::vector<std::size_t> boundary_nodes; // per boundary condition
  // per sample, per load: its total applied force x, y, z [N]; its node count
  std::vector<double> load_forces;
  std::vector<std::size_t> load_nodes;
  // at each field time: the broken bonds' reference midpoints (x, y, z [m], flattened) of the
  // bonds broken since t = 0, and their count
  std::vector<double> field_times;
  std::vector<std::vector<double>> crack_points;
  // per sample: t, kinetic, elastic, contact, total, boundary work [J], momentum x, y, z
  std::vector<double> energy_samples;
  // (E - E0 - W) / max(E0, |W|) at the end: minus the fraction fracture, plasticity and
  // contact damping dissipated (<= 0 up to round-off)
  double initial_energy = 0., unaccounted_energy = 0.;
  std::size_t steps = 0, nodes = 0, half_bonds = 0;
  double dt = 0., stable_dt = 0., seconds = 0., seconds_stepping = 0.;
  bool resumed = false;
  std::uint64_t state_hash = 0;
};

// prepare(sys) runs before the pre-cracks and finalize(): property fields, perturbations.
// observer.field is called at the field times, observer.step after each step, observer.start
// after set-up (System::share_nodes allowed), observer.finish at the end.
SpecimenResult run_specimen(const SpecimenProblem& p,
                            const std::function<void(System&)>& prepare = {},
                            const ImpactObserver& observer = {}, const ImpactControl& control = {});

} // namespace periscale::peridynamics

#pragma once
// One impact realization from start to end as a library call: the one driver of the `impact`
// workflow and of every Monte Carlo study. Build the bodies, let the caller prepare the
// heterogeneity, step to the end time (an integer number of steps lands exactly on it), and
// return what the studies average: the wave speed (paper's first-motion fit, also before and
// across a joint), the bulk-front speed (cross-section momentum, SectionArrivals), tracer
// histories, damage, spall by three criteria, mid-plane speed fields at the output times and the
// final speed of every node. Callers add output (snapshots, extra tracers, progress) through an
// ImpactObserver and get checkpoint/resume through ImpactControl.
#include "periscale/peridynamics/measurements.h"
#include "periscale/peridynamics/system.h"

#include <functional>
#include <string>
#include <vector>

namespace periscale::peridynamics {

struct ImpactProblem {
  std::vector<BodySpec> bodies; // bodies[target_body] is the column the tracers run along
  std::size_t target_body = 1;
  SolverOptions options;
  double speed = 100.;      // impact speed [m/s] (for the first-motion threshold)
  double end_time = 250e-6; // [s]; the step is shortened so that an integer number lands on it
  double threshold_fraction = 1e-3; // first motion: speed > fraction * impact speed
  // bulk front (SectionArrivals): a cross-section's mean x-velocity > fraction * impact speed
  // (0.1: at 4000 m/s the decaying shock passes 400 m/s over the whole fit range, 1400 m/s
  // only over its first half; docs/peridynamics.md, "Wave speed at 4000 m/s")
  double section_threshold_fraction = 0.1;
  double fit_from = 0.2, fit_to = 0.9; // fraction of the column length used in the fit
  // Reference x [m] where the centre line crosses a joint (NaN: none): the wave speed is then
  // also fitted before it (fit_from .. joint_x - w) and across it (joint_x + w .. fit_to), w =
  // joint_half_width_x, the half extent along the tracers' line of a joint of finite thickness
  // ((thickness / 2 + the line's offset from joint_x's point) / |n_x|): the nodes inside it have
  // lost every bond and first move late, by contact, so they belong to neither side.
  double joint_x = NAN;
  double joint_half_width_x = 0.;    // [m]
  std::vector<double> field_times;   // mid-plane speed snapshots [s] (<= end_time)
  std::size_t history_samples = 250; // tracer histories on this many equal intervals
  // Spall criteria (measurements.h): rear region and speed excess of the ejection criterion,
  // damage threshold of the damage-plane criterion.
  double spall_rear_fraction = 0.25, spall_speed_excess = 50., spall_damage_threshold = 0.4;
  // Stop as unstable when the total energy grows by more than this fraction of the initial
  // energy (it can only fall: bonds break, yield, the impactor does no work on the system).
  double max_energy_growth = 0.02;
  // steps between energy/momentum samples (one sample costs ~10 steps' work on the paper
  // problem, so not every step)
  std::size_t energy_interval = 100;
  void validate() const;
};

struct MidplaneLayout {
  std::vector<double> x, y; // reference positions of the mid-plane nodes (z nearest the
                            // column's centre) of every body [m]
  double z = 0.;            // their reference z [m]
  std::vector<std::int32_t> body;
  std::vector<std::size_t> node;
};
MidplaneLayout midplane_layout(const System& s, std::size_t target_body);

// Hooks for the caller's own output; every one optional.
struct ImpactObserver {
  // after set-up (and any resume); may call System::share_nodes (collective) for nodes it reads
  std::function<void(System&, bool resumed)> start;
  std::function<void(const System&, std::size_t field)> field; // at output time `field`
  std::function<void(const System&)> step;                     // after every step
  // Under a domain decomposition a rank holds positions and velocities only for its property
  // window and the nodes it shares (System::kinematic_slot), current for its own nodes: start
  // sees the centre-line tracers and what it shares itself; the step observer the centre-line
  // tracers and these nodes (asked once, after start); the field observer the rank's own nodes
  // and the mid-plane nodes (write collectively, as the impact workflow's snapshots do); the
  // finish observer the rank's own nodes (find_fragments and the other collective measurements
  // need no more).
  std::function<std::vector<std::size_t>(const System&)> step_nodes;
  std::function<void(const System&)> finish; // the final state
};

// Checkpoint/resume (off when path is empty): the state, tracers, histories, field records and
// energy samples are saved every `interval` steps under a signature; a run finding a matching
// checkpoint resumes from it and ends bit-identical to an uninterrupted one.
struct ImpactControl {
  std::string checkpoint_path, signature;
  std::size_t checkpoint_interval = 0;
  std::function<void(h5::File&)> save_extra;       // the caller's own datasets
  std::function<void(const h5::File&)> load_extra; // and their restore
  // Spread this one run over the ranks of `domain` (System::distribute; MPI_COMM_NULL: this
  // process alone). Every rank calls run_impact with the same problem and gets the same
  // result, bit-identical to one rank (final_speed excepted: rank 0's alone); damage(),
  // energies() and the measurements are collective (every rank's observer must call them
  // alike), and checkpoints are written collectively (each rank its own nodes).
  MPI_Comm domain = MPI_COMM_NULL;
};

struct ImpactResult {
  WaveSpeedFit fit, fit_before_joint, fit_across_joint;
  Tracers tracers;                           // the centre-line tracers, every step
  SectionArrivals section_arrivals;          // bulk-front arrival at every cross-section
  WaveSpeedFit section_fit;                  // its line over the same x range as `fit`
  std::vector<double> history_time;          // [s], history_samples + 1 points from 0
  std::vector<double> history_vx;            // (samples + 1) x 4: x-velocity [m/s] of the centre-
                                             // line tracers at 1/4, 1/2, 3/4 and the rear face
  std::vector<double> field_times;           // actual times of the mid-plane snapshots [s]
  std::vector<float> midplane_speed;         // fields x midplane nodes [m/s]
  std::vector<float> midplane_x, midplane_y; // current positions, same shape [m]
  std::vector<RearEjection> rear_ejection;   // at each field time
  // every node at the end [m/s]; under a domain decomposition on the domain's rank 0 only (the
  // rank that writes results; gathered there alone), empty on the others
  std::vector<float> final_speed;
  std::vector<float> final_damage_midplane;
  double column_damage = 0.;          // mean damage of the target body's nodes at the end
  SpallResult spall;                  // connectivity criterion at the end
  DamagePlane damage_plane;           // damage-plane criterion at the end
  double damage_plane_time = NAN;     // first history sample at which the damage plane held [s]
  double ejection_time = NAN;         // first field time with rear ejection [s]
  std::vector<double> energy_samples; // per sample: t, kinetic, elastic, contact, total [J],
                                      // momentum x, y, z [kg m/s]
  std::size_t steps = 0, nodes = 0, half_bonds = 0;
  double dt = 0., seconds = 0., seconds_stepping = 0., energy_change = 0., momentum_error = 0.;
  double initial_energy = 0.;
  double stable_dt = 0., contact_travel_dt = 0.; // the step's two bounds [s] (dt <= both)
  double predicted_wave_speed = 0.;              // lattice long-wave speed of the target [m/s]
  bool resumed = false;
  std::uint64_t state_hash = 0;
};

// The most steps one run takes: a time step that needs more (a safety factor of 1e-300, a
// density of 1e-300 kg/m^3) is refused before any work, naming the parameters it follows from.
inline constexpr double max_impact_steps = 1e9;

// The step shortened so that an integer number of steps ends exactly at end_time (the same end
// time for any safety factor); returns that number. A step that needs more than
// max_impact_steps is refused, naming the parameters it follows from.
std::size_t fit_steps_to_end_time(System& sys, double end_time);

// prepare(sys) runs before finalize(): fill the property fields, perturb, cut joints.
ImpactResult run_impact(const ImpactProblem& p, const std::function<void(System&)>& prepare = {},
                        const ImpactObserver& observer = {}, const ImpactControl& control = {});

} // namespace periscale::peridynamics

#pragma once
// One impact realization from start to end as a library call (the unit of work of the Monte
// Carlo studies): build the bodies, let the caller prepare the heterogeneity, step to the end
// time, and return what the studies average: the wave speed (paper's first-motion fit), tracer
// velocity histories on a fixed time grid, damage, spall, mid-plane speed fields at the output
// times and the final speed of every node.
#include "periscale/peridynamics/measurements.h"
#include "periscale/peridynamics/system.h"

#include <functional>
#include <vector>

namespace periscale::peridynamics {

struct ImpactProblem {
  std::vector<BodySpec> bodies; // bodies[target_body] is the column the tracers run along
  std::size_t target_body = 1;
  SolverOptions options;
  double speed = 100.;      // impact speed [m/s] (for the first-motion threshold)
  double end_time = 250e-6; // [s]; the step is shortened so that an integer number lands on it
  double threshold_fraction = 1e-3;    // first motion: speed > fraction * impact speed
  double fit_from = 0.2, fit_to = 0.9; // fraction of the column length used in the fit
  std::vector<double> field_times;     // mid-plane speed snapshots [s] (<= end_time)
  std::size_t history_samples = 250;   // tracer histories on this many equal intervals
  void validate() const;
};

struct MidplaneLayout {
  std::vector<double> x, y; // reference positions of the mid-plane nodes (z nearest the
                            // column's centre) of every body [m]
  std::vector<std::int32_t> body;
  std::vector<std::size_t> node;
};
MidplaneLayout midplane_layout(const System& s, std::size_t target_body);

struct ImpactResult {
  WaveSpeedFit fit;
  std::vector<double> history_time;          // [s], history_samples + 1 points from 0
  std::vector<double> history_vx;            // (samples + 1) x 4: x-velocity [m/s] of the centre-
                                             // line tracers at 1/4, 1/2, 3/4 and the rear face
  std::vector<double> field_times;           // actual times of the mid-plane snapshots [s]
  std::vector<float> midplane_speed;         // fields x midplane nodes [m/s]
  std::vector<float> midplane_x, midplane_y; // current positions, same shape [m]
  std::vector<float> final_speed;            // every node at the end [m/s]
  std::vector<float> final_damage_midplane;
  double column_damage = 0.; // mean damage of the target body's nodes at the end
  SpallResult spall;
  std::size_t steps = 0, nodes = 0, half_bonds = 0;
  double dt = 0., seconds = 0., energy_change = 0., momentum_error = 0.;
  std::uint64_t state_hash = 0;
};

// prepare(sys) runs before finalize(): fill the property fields, perturb, cut joints.
ImpactResult run_impact(const ImpactProblem& p, const std::function<void(System&)>& prepare = {});

} // namespace periscale::peridynamics

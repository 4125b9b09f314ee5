// What one impact run measures while it steps (run_impact, impact_run.h): the centre-line
// tracers and cross-sections every step, the tracer histories on equal intervals, energy and
// momentum samples, the mid-plane fields at the output times, and at the end the fits, damage
// and spall criteria. Its measurements are saved with the checkpoint and restored on resume
// (impact_run_checkpoint.cc). Under a domain decomposition every method is called on every
// rank alike (several are collective).
#pragma once

#include "periscale/peridynamics/impact_run.h"

#include <array>
#include <cstddef>
#include <vector>

namespace periscale::peridynamics::detail {

class ImpactRecorder {
public:
  // Lays out the probes on the finalized system; the initial energy, momentum, fragment labels
  // and damage are taken here (before any resume).
  ImpactRecorder(System& sys, const ImpactProblem& p, const ImpactObserver& obs, ImpactResult& r);

  // Before the first step, after any resume: the tracers' nodes shared, and for a run that does
  // not resume the samples at t = 0.
  void begin(bool resumed);
  // After each step: tracers, sections, histories, fields and energies that fall due.
  void record_step(std::size_t total_steps);
  // The end of the run: fits, final speeds, damage, spall, step statistics, hash.
  void finish();

  // The measurements so far, with the checkpoint (impact_run_checkpoint.cc).
  void save(h5::File& f) const;
  // Into a copy of the result: a damaged file leaves it as it was.
  void load(const h5::File& f, const ImpactControl& ctl);

  // The nodes current on every rank after each step (the tracers and the observer's own).
  std::vector<std::size_t> shared_nodes() const;
  const std::vector<std::size_t>& line() const { return line_; }

private:
  System& sys_;
  const ImpactProblem& p_;
  const ImpactObserver& obs_;
  ImpactResult& r_;
  std::vector<std::size_t> line_; // centre line of the column, along x
  std::array<std::size_t, 4> probe_{};
  MidplaneLayout mid_;
  std::vector<std::size_t> initial_labels_; // fragment labels of the rank's own nodes at t = 0
  std::vector<double> initial_damage_;      // damage of the rank's own nodes at t = 0
  std::array<double, 3> initial_momentum_{};
  std::vector<double> field_times_; // the output times that fall within the run, sorted
  std::size_t next_field_ = 0, next_history_ = 0;

  std::vector<double> added_damage() const;
  void record_history();
  void sample_energy();
  void record_field(std::size_t index);
};

} // namespace periscale::peridynamics::detail

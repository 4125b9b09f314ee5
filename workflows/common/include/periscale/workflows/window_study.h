#pragma once
// The window studies' one driver (bounds_convergence, finite_strain_bounds, permeability_bounds),
// as StudyDefinition is the peridynamic studies': an ensemble of windows of delta grains per
// window size, under a list of boundary conditions, spread over ranks and threads
// (run_spread, spread.h) or solved by all ranks together. The driver owns the process (MPI, the
// command line, the errors), the study/ entries every window study has (deltas, realizations,
// seed, boundary_conditions) and output/plots, and the closing files (parameters.prm,
// run_files.txt); a study declares its own sections and runs its windows and outputs.
#include "periscale/core/hdf5_io.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/mpi_session.h"

#include <deal.II/base/parameter_handler.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace periscale::workflows {

// How a study documents the common study/ entries (its defaults, its boundary conditions).
struct WindowEnsembleEntries {
  std::string deltas = "1, 2, 4";
  std::string deltas_doc = "Window sizes delta = L / d (distinct).";
  std::string realizations = "16";
  std::string realizations_doc = "Windows per delta.";
  std::string seed_doc = "Master seed; window r of delta draws from the stream (seed, delta, r).";
  std::string boundary_conditions;         // the default list, e.g. "d, t, dt"
  std::string boundary_conditions_allowed; // a|b|c
  std::string boundary_conditions_doc;
};

// The common entries as read and checked: deltas distinct, boundary conditions a non-empty list
// of distinct names (each study turns them into its own enum).
struct WindowEnsemble {
  std::vector<std::size_t> deltas;
  std::size_t realizations = 1;
  std::uint64_t seed = 0;
  std::vector<std::string> boundary_conditions;
  bool plots = true;
  // (delta index, realization) of every window, delta by delta, `windows` per delta
  std::vector<std::pair<std::size_t, std::size_t>> jobs(std::size_t windows) const;
};

struct WindowStudyDefinition {
  std::string name, description;
  MpiSession::Threads threads = MpiSession::Threads::funneled;
  WindowEnsembleEntries ensemble;
  // the study's own sections (and any further study/ entries)
  std::function<void(dealii::ParameterHandler&)> declare;
  // reads its own sections, solves the windows, writes its outputs on rank 0; returns whether
  // this rank wrote the study's outputs (the driver then adds parameters.prm and run_files.txt)
  std::function<bool(App&, const WindowEnsemble&, const MpiSession&)> run;
};

// windows.h5's row index: /delta and /realization of every window, delta by delta (windows[di]
// rows of delta di, realizations 0 ..); note adds to the realization's description.
void write_window_rows(h5::File& f, const std::vector<std::size_t>& deltas,
                       const std::vector<std::size_t>& windows, const std::string& note = "");

// main() of a window study: 0 on success (and after --help), 1 after an error, reported once (by
// rank 0) with the parameter's origin.
int run_window_study(int argc, char** argv, const WindowStudyDefinition& def);

} // namespace periscale::workflows

#pragma once
// bounds_convergence's results: the ensemble statistics of each (delta, physics, BC) and the
// outputs written from them (table.csv, summary.json, windows.h5, the figures, report.md).
#include "bounds_setup.h"

#include "periscale/workflows/app.h"

#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace periscale::workflows::bounds {

// Ensemble estimate of one tensor entry over a delta's windows. Antithetic: the independent
// units are the pair means (windows 2i, 2i+1), so the CI is over N/2 units.
struct Estimate {
  double mean = 0., sd = 0., ci95 = NAN; // sd: of the windows; ci95: of the mean (Student t)
  std::size_t units = 0;
};
Estimate estimate(const std::vector<double>& x, bool antithetic);

// Statistics of one (delta, physics, bc): per entry of C (d, dt) or S (t) over the windows;
// `shown` is stiffness-like (t: the inverse of the mean compliance, CI of its diagonal by
// the delta method ci(S_ii) / S_ii^2).
struct Stats {
  std::vector<Estimate> entry;            // nv^2
  std::vector<double> mean, shown;        // nv^2
  std::vector<double> shown_sd, shown_ci; // diagonal, nv
  double hm = 0., seconds = 0., asymmetry = 0.;
  std::size_t units = 0;
};

// What the windows gave, for the outputs: per delta the windows' values (per_window each, in
// realization order: volume fractions, then per (physics, bc) C, S, max |HM|, seconds,
// asymmetry), the largest dofs, the naive tensors per physics, and the statistics.
struct Ensemble {
  std::size_t nphases = 0, per_window = 0;
  const std::vector<std::vector<double>>& store;
  const std::vector<double>& dofs;
  const std::vector<std::vector<double>>&naive_a, &naive_h;
  const homogenization::Phase &avg, &harm; // the naive phases (arithmetic, harmonic)
  std::size_t windows_first = 0;           // windows per delta of the first round
  const std::vector<bool>& reached;        // per delta: the sampling target was met
  std::function<std::size_t(std::size_t pi, std::size_t bi)> slot_offset;
  std::function<Stats(std::size_t di, std::size_t pi, std::size_t bi)> stats;
};

// table.csv, summary.json, windows.h5, the figures and report.md (rank 0)
bool write_outputs(App& app, const BoundsSetup& su, const Ensemble& ens, int ranks);

} // namespace periscale::workflows::bounds

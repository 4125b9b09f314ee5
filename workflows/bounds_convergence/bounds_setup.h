#pragma once
// bounds_convergence's set-up: the parameters as read and checked (nothing runs on invalid
// input, a window that would not fit in memory included) and the window factory.
#include "periscale/homogenization/apparent.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/window_study.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace periscale::workflows::bounds {

struct BoundsSetup {
  std::string type; // microstructure/type
  int dim = 2;
  double p = 0.5, contrast = 1.; // volume fraction of phase 1, phase 1 / phase 0
  std::size_t ppg = 1;           // pixels per grain
  homogenization::Phase a, b;    // phase 0 and phase 1 = phase 0 x contrast
  double gpw = 1.;               // polycrystal: grains per delta^dim
  std::string h5file, h5set, table_file;
  std::vector<std::size_t> deltas;         // {0} for type = hdf5 (the file's one window)
  std::size_t N = 1, N_max = 1, batch = 1; // windows per delta (first batch), cap, batch
  double target_ci = 0.;
  std::uint64_t seed = 0;
  std::vector<homogenization::Physics> physics;
  std::vector<homogenization::BoundaryCondition> bcs;
  homogenization::WindowOptions wo;
  bool distributed = false, plots = true, antithetic = false;
  std::array<std::size_t, 3> file_n{0, 0, 0}; // type = hdf5: the file's window
  // the phases and the volume fractions the classical bounds and naive averages use
  std::vector<homogenization::Phase> phases;
  std::vector<double> fractions;
};

BoundsSetup read_setup(App& app, const WindowEnsemble& ensemble, int ranks);

// Window r of size delta (antithetic: window 2i+1 = window 2i with the phases swapped).
homogenization::Microstructure window(const BoundsSetup& su, std::size_t delta, std::uint64_t r);

} // namespace periscale::workflows::bounds

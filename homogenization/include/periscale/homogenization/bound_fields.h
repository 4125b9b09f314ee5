#pragma once
// Bound fields (input of the peridynamic pipeline): a large microstructure is tiled by windows
// of `window_pixels` per edge moved by `stride` pixels (stride = window: tiling; smaller:
// sliding windows); each window gives C^d_delta, S^t_delta (and C^dt on request) at its
// centre, the isotropic reductions K^d, K^t (pure dilatation / pure pressure) and G^d, G^t,
// and the exact window-averaged density. Windows are independent and solved on OpenMP threads (in
// sequence under MPI without MPI_THREAD_MULTIPLE); the fields do not depend on the thread count.
#include "periscale/homogenization/apparent.h"

#include <string>

namespace periscale::homogenization {

struct BoundFields {
  int dim = 3;
  Physics physics = Physics::elasticity;
  std::array<std::size_t, 3> n{1, 1, 1}; // windows per axis (C order, last fastest)
  std::size_t window_pixels = 1, stride = 1;
  double pixel_size = 1.; // [m]
  std::vector<BoundaryCondition> bcs;
  std::vector<std::vector<double>> C;              // per BC: windows x nv^2 (C for d/dt, S for t)
  std::vector<double> K_d, K_t, G_d, G_t, density; // per window (NaN where the BC is absent)
  std::size_t size() const { return n[0] * n[1] * n[2]; }
  double seconds = 0.;
};

BoundFields bound_fields(const Microstructure& m, std::size_t window_pixels, std::size_t stride,
                         const WindowOptions& o, const std::vector<BoundaryCondition>& bcs);

// HDF5 (datasets /K_d, /K_t, /G_d, /G_t, /density shaped like the window grid, /C_<bc>) and an
// XDMF next to it (ParaView: window centres as a 3D regular grid).
void write_bound_fields(const std::string& h5_path, const BoundFields& f,
                        const std::string& signature);

} // namespace periscale::homogenization

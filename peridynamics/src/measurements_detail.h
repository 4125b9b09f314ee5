#pragma once
// What measurements.cc and fragments.cc share and nothing else sees.
#include "periscale/peridynamics/system.h"

#include <vector>

namespace periscale::peridynamics::detail {

// Per slab of `body`: mass and x-momentum of the active nodes, summed by the slab's owner
// (slab-granular ownership; the caller reduces), for the slabs whose want[ix] is NaN (every
// slab when want is null).
void section_sums(const System& s, int body, const std::vector<double>* want, double* m,
                  double* mv);

} // namespace periscale::peridynamics::detail

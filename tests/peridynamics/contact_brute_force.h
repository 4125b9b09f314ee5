#pragma once
// Independent reference for the contact Verlet list: a brute-force double loop over all ordered
// node pairs. Listed: every pair that is not family (same body, lattice offset within the
// horizon 3 h: their contact is applied in the bond kernel) with current distance
// r < min(0.9 |X_i - X_j|, 1.35 h) + skin (X: reference positions).
#include "periscale/peridynamics/system.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace periscale::peridynamics {

struct BrutePairs {
  std::size_t all = 0, same_body = 0; // ordered pairs; those within one body
};

// lx, ly, lz: lattice positions (before any perturbation); x, y, z: current positions
inline BrutePairs brute_force_contact_pairs(const System& s, const std::vector<double>& lx,
                                            const std::vector<double>& ly,
                                            const std::vector<double>& lz,
                                            const std::vector<double>& x,
                                            const std::vector<double>& y,
                                            const std::vector<double>& z) {
  const double h = s.options().spacing, skin = s.options().contact.skin_factor * h;
  BrutePairs n;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = 0; j < s.size(); ++j) {
      if (i == j) continue;
      const double L = std::hypot(lx[i] - lx[j], ly[i] - ly[j], lz[i] - lz[j]);
      const double R = std::hypot(s.rx[i] - s.rx[j], s.ry[i] - s.ry[j], s.rz[i] - s.rz[j]);
      const double r = std::hypot(x[i] - x[j], y[i] - y[j], z[i] - z[j]);
      const bool same = s.body_of(i) == s.body_of(j);
      const bool family = same && L <= 3. * h * (1 + 1e-9);
      const bool listed = !family && r < std::min(0.9 * R, 1.35 * h) + skin;
      n.all += listed;
      n.same_body += listed && same;
    }
  return n;
}

} // namespace periscale::peridynamics

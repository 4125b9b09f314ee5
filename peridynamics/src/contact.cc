#include "periscale/peridynamics/contact.h"

#include "periscale/peridynamics/bond_models.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

namespace periscale::peridynamics {

void Contact::remember_positions(const OwnNodes& own) {
  const std::size_t a = own.s0, e = a + (own.i1 - own.i0);
  bx_.assign(own.px + a, own.px + e);
  by_.assign(own.py + a, own.py + e);
  bz_.assign(own.pz + a, own.pz + e);
}

bool Contact::stale(const OwnNodes& own, double skin, const Domain& domain) const {
  // A pair's status can change only if the two ends moved by `skin` relative to each other
  // since the build. |du_i - du_j| <= |du_i - u_c| + |du_j - u_c| for any u_c; we take u_c the
  // centre of the displacements' bounding box, so a rigid drift of everything (or half of a
  // relative drift) costs nothing: stale iff 2 max_i |du_i - u_c| >= skin.
  if (!built()) return true;
  // each rank its own nodes; min, max and "or" are exact, so every rank decides alike
  const std::int64_t i0 = std::int64_t(own.i0), N = std::int64_t(own.i1), s0 = std::int64_t(own.s0);
  const double *px = own.px, *py = own.py, *pz = own.pz;
  double lo0 = INFINITY, lo1 = INFINITY, lo2 = INFINITY, hi0 = -INFINITY, hi1 = -INFINITY,
         hi2 = -INFINITY;
#pragma omp parallel for schedule(static) reduction(min                                            \
                                                    : lo0, lo1, lo2) reduction(max                 \
                                                                               : hi0, hi1, hi2)
  for (std::int64_t i = i0; i < N; ++i) {
    if (!own.active[i]) continue;
    const std::size_t o = std::size_t(i - i0), w = std::size_t(s0 + (i - i0));
    const double dx = px[w] - bx_[o], dy = py[w] - by_[o], dz = pz[w] - bz_[o];
    lo0 = std::min(lo0, dx), hi0 = std::max(hi0, dx);
    lo1 = std::min(lo1, dy), hi1 = std::max(hi1, dy);
    lo2 = std::min(lo2, dz), hi2 = std::max(hi2, dz);
  }
  if (domain.distributed()) {
    double lo[3] = {lo0, lo1, lo2}, hi[3] = {hi0, hi1, hi2};
    domain.min(lo, 3);
    domain.max(hi, 3);
    lo0 = lo[0], lo1 = lo[1], lo2 = lo[2], hi0 = hi[0], hi1 = hi[1], hi2 = hi[2];
  }
  const double c0 = 0.5 * (lo0 + hi0), c1 = 0.5 * (lo1 + hi1), c2 = 0.5 * (lo2 + hi2);
  const double lim = 0.25 * std::pow(skin, 2);
  bool stale = false;
#pragma omp parallel for schedule(static) reduction(|| : stale)
  for (std::int64_t i = i0; i < N; ++i) {
    if (!own.active[i]) continue;
    const std::size_t o = std::size_t(i - i0), w = std::size_t(s0 + (i - i0));
    const double dx = px[w] - bx_[o] - c0, dy = py[w] - by_[o] - c1, dz = pz[w] - bz_[o] - c2;
    if (dx * dx + dy * dy + dz * dz >= lim) stale = true;
  }
  return domain.any(stale);
}

void Contact::add_forces(const OwnNodes& own, double spacing, const double* inv_density,
                         std::size_t bond_lo, double* ax, double* ay, double* az) const {
  const std::int64_t i0 = std::int64_t(own.i0), i1 = std::int64_t(own.i1),
                     s0 = std::int64_t(own.s0);
  const double *px = own.px, *py = own.py, *pz = own.pz;
#pragma omp parallel for schedule(static)
  for (std::int64_t i = i0; i < i1; ++i) {
    double fx = 0., fy = 0., fz = 0.;
    const std::size_t wi = std::size_t(s0 + (i - i0));
    for (std::size_t p = list.begin(std::size_t(i)); p < list.end(std::size_t(i)); ++p) {
      const std::size_t wj = partner_slot[p];
      const double dx = px[wj] - px[wi], dy = py[wj] - py[wi], dz = pz[wj] - pz[wi];
      const double r2 = dx * dx + dy * dy + dz * dz, d = list.d[p];
      if (r2 >= d * d) continue;
      const double r = std::sqrt(r2);
      // repulsive: along -(x_j - x_i); coincident nodes get no force rather than a NaN
      const double coef =
          -stiffness[p] * ContactLaw::penetration(d, r) / std::max(r, 1e-6 * spacing);
      fx += coef * dx;
      fy += coef * dy;
      fz += coef * dz;
    }
    if (fx != 0. || fy != 0. || fz != 0.) {
      const std::size_t w = std::size_t(i) - bond_lo;
      const double inv_rho = inv_density[w];
      ax[w] += fx * inv_rho;
      ay[w] += fy * inv_rho;
      az[w] += fz * inv_rho;
    }
  }
}

} // namespace periscale::peridynamics

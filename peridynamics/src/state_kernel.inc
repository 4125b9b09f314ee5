// The state-based force kernel (linear peridynamic solid, LPS; Silling et al. 2007, J. Elast. 88,
// eqs. (41)-(43) and Sec. 15), included once per instruction set by kernel_<isa>.cc after
// bond_kernel.inc (same namespace, same layout, same rules: branch-free selects, masks joined
// with &, a fixed summation order).
//
// Notation per bond of node i (reference length |xi| = r0, current length r, extension
// e = r - r0, influence omega, partial volume beta, node volume V):
//   m_i     = sum_j omega |xi|^2 beta V                         weighted volume (eq. 41)
//   theta_i = 3 / m_i sum_j omega |xi| e beta V                 dilatation (eq. 42)
//   t_ij    = 3 K_i theta_i / m_i omega |xi| + 15 G_i / m_i omega e^d,  e^d = e - theta_i |xi| / 3
//           = omega (b_i e + a_i |xi|),  a_i = (3 K_i - 5 G_i) theta_i / m_i,  b_i = 15 G_i / m_i
//   f_i     = sum_j (t_ij + t_ji) M_ij beta V                   (M: deformed bond direction)
// m_i is summed once, in System::finalize, over the family the node starts with (its bonds
// inside the body, pre-cut ones included, initially broken ones not), so a free surface needs no
// correction; it is then fixed, as in LAMMPS peri/lps and Peridigm. theta_i sums over the bonds
// that carry force now (intact, and pre-cut bonds, whose extension counts as min(e, 0): a closed
// crack, see bond_models.h). Recomputing m over the intact bonds after failure was tried and is
// unstable at a fixed step: a node left with a few short bonds has m ~ |xi|^2 and a stiffness
// 15 G / m up to ~5x the interior one (energy +429 % at 100 m/s, 1 mm). Heterogeneous pairs
// need no mixing rule: each end contributes its own K, G, theta, m (t_ij + t_ji).
//
// Pass 1 (gather, every offset of every node; each node writes only its own copy of the bond
// state, and both ends reach the same failure decision from bit-identical stretches) decides
// failure and forms theta, a, b. Pass 2 is the half-bond pass of bond_kernel.inc with the
// pair force omega ((b_i + b_j) e + (a_i + a_j) |xi|) in place of the bond law, plus the same
// contact.
#include "periscale/peridynamics/bond_models.h"
// (bond_models.h opens the ISA namespace as inline: it must come before bond_kernel.h)
#include "bond_kernel.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace periscale::peridynamics::PERISCALE_KERNEL_ISA {

namespace {

// lane_range and add_reactions_and_divide_by_density come from bond_kernel.inc (same
// translation unit, same anonymous namespace).

// Index of entry (i0, k) of the per-bond double arrays (they hold the bond window only).
inline std::int64_t bond_window_entry(const KernelData& D, std::size_t k, std::size_t i0) {
  return std::int64_t(k * D.bond_stride) + std::int64_t(i0) - std::int64_t(D.bond_lo);
}

template <bool Uniform, bool Perturbed, bool Cut>
void lps_dilatation(const KernelData& D, const KernelBody& b) {
  const std::size_t K = D.K, nx = b.nx, slab = b.ny * b.nz;
  const double s0b = b.critical_stretch;
  const double w_min = StrengthMixing::weight_of_minimum(D.minimum_strength_rule);
  const bool inverse = D.influence_inverse_distance;
#pragma omp parallel
  {
    std::vector<double> tq(slab);
    // theta, a, b of every node the half-bond pass reads: its slabs and R more ahead
    const std::size_t R = D.reaction_slabs;
#pragma omp for schedule(static)
    for (std::int64_t sx = std::int64_t(force_begin(b, R));
         sx < std::int64_t(std::min(nx, b.own_end + R)); ++sx) {
      const std::size_t i0 = b.first + std::size_t(sx) * slab;
      std::fill(tq.begin(), tq.end(), 0.);
      double* __restrict TQ = tq.data();
      for (std::size_t k = 0; k < K; ++k) { // every offset, ascending: a fixed order per node
        const auto& o = D.offset[k];
        const long jx = long(sx) + o[0];
        if (jx < 0 || jx >= long(nx)) continue;
        std::size_t lo, hi;
        if (!lane_range(long(o[1]) * long(b.nz) + o[2], slab, lo, hi)) continue;
        const std::int64_t d = b.linear_offset[k];
        std::uint8_t* __restrict st = D.bond_state + bond_window_entry(D, k, i0);
        const double* bl = Perturbed ? D.bond_length + bond_window_entry(D, k, i0) : nullptr;
        const double len_k = D.length[k], bV = D.volume_factor[k] * D.volume;
        const double om_k = StateLaw::influence(inverse, D.delta, len_k);
        const std::int64_t pw = std::int64_t(i0) - std::int64_t(D.property_lo);
        const double *Xi = D.px + pw, *Yi = D.py + pw, *Zi = D.pz + pw; // (property window)
        const double *Xj = Xi + d, *Yj = Yi + d, *Zj = Zi + d;
        const double* s0i = D.critical_stretch + (std::int64_t(i0) - std::int64_t(D.property_lo));
        const double* s0j = s0i + d;
#pragma omp simd
        for (std::size_t z = lo; z < hi; ++z) {
          const std::uint8_t state = st[z];
          const bool ok = state == bond_intact;
          const bool cut = Cut && state == bond_cut;
          const bool present = state != bond_absent;
          const double r0 = Perturbed ? (present ? bl[z] : len_k) : len_k;
          const double dx = Xj[z] - Xi[z], dy = Yj[z] - Yi[z], dz = Zj[z] - Zi[z];
          const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
          const double e = r - r0;
          const double s = Perturbed ? e / r0 : r / len_k - 1.;
          const double s0 = Uniform ? s0b : StrengthMixing::blend(s0i[z], s0j[z], w_min);
          const bool fails = BondFailure::fails(ok, s, s0);
          if (fails) st[z] = bond_broken; // a masked store (bond_kernel.inc)
          const bool carries = (ok & !fails) | cut;
          const double ebar = cut ? std::min(e, 0.) : e;
          const double om = Perturbed ? StateLaw::influence(inverse, D.delta, r0) : om_k;
          TQ[z] += carries ? StateLaw::dilatation_term(om * bV, r0, ebar) : 0.;
        }
      }
      for (std::size_t q = 0; q < slab; ++q) {
        const std::size_t w = i0 + q - D.bond_lo, p = i0 + q - D.property_lo;
        const double m = D.weighted_volume[w];
        const double theta = StateLaw::dilatation(m, TQ[q]);
        D.dilatation[w] = theta;
        D.lps_a[w] = StateLaw::a(D.bulk_modulus[p], D.shear_modulus[p], theta, m);
        D.lps_b[w] = StateLaw::b(D.shear_modulus[p], m);
      }
    }
  }
}

template <bool Uniform, bool Perturbed, bool Contact, bool Cut>
void lps_pair_forces(const KernelData& D, const KernelBody& b) {
  const std::size_t K = D.K, nx = b.nx, slab = b.ny * b.nz, NB = D.bond_stride;
  const std::int64_t LO = std::int64_t(D.bond_lo);
  const double cb = b.micromodulus;
  const double c_df = D.contact_distance_factor, c_dmax = D.contact_max_distance;
  const double c_kb = ContactLaw::stiffness(D.contact_factor, cb, D.volume, D.delta);
  const bool inverse = D.influence_inverse_distance;
  double* const G = D.reaction;
  const double* A = D.lps_a;
  const double* B = D.lps_b;
#pragma omp parallel
  {
    std::vector<double> fx(slab), fy(slab), fz(slab), bx(slab), by(slab), bz(slab);
#pragma omp for schedule(static)
    for (std::int64_t sx = std::int64_t(force_begin(b, D.reaction_slabs));
         sx < std::int64_t(b.own_end); ++sx) {
      const std::size_t i0 = b.first + std::size_t(sx) * slab;
      for (auto* v : {&fx, &fy, &fz, &bx, &by, &bz}) std::fill(v->begin(), v->end(), 0.);
      double* __restrict FX = fx.data();
      double* __restrict FY = fy.data();
      double* __restrict FZ = fz.data();
      for (std::size_t k = K / 2; k < K; ++k) { // forward offsets: each bond once
        const auto& o = D.offset[k];
        if (long(sx) + o[0] >= long(nx)) continue;
        const long shift = long(o[1]) * long(b.nz) + o[2];
        std::size_t lo, hi;
        if (!lane_range(shift, slab, lo, hi)) continue;
        const std::int64_t d = b.linear_offset[k];
        const std::uint8_t* st = D.bond_state + bond_window_entry(D, k, i0); // pass 1
        const double* bc = Uniform ? nullptr : D.bond_c + bond_window_entry(D, k - K / 2, i0);
        const double* bl = Perturbed ? D.bond_length + bond_window_entry(D, k, i0) : nullptr;
        double* __restrict TX;
        double* __restrict TY;
        double* __restrict TZ;
        if (o[0] == 0) {
          TX = bx.data() + shift;
          TY = by.data() + shift;
          TZ = bz.data() + shift;
        } else {
          const std::int64_t g =
              std::int64_t(std::size_t(o[0] - 1) * 3 * NB) + std::int64_t(i0) + d - LO;
          TX = G + g;
          TY = G + g + std::int64_t(NB);
          TZ = G + g + 2 * std::int64_t(NB);
        }
        const double len_k = D.length[k], bV = D.volume_factor[k] * D.volume;
        const double om_k = StateLaw::influence(inverse, D.delta, len_k);
        const double dk = ContactLaw::distance(c_df, c_dmax, len_k);
        const double kc_scale =
            ContactLaw::per_bond_row(D.contact_factor, D.volume_factor[k], D.delta);
        const std::int64_t pw = std::int64_t(i0) - std::int64_t(D.property_lo);
        const double *Xi = D.px + pw, *Yi = D.py + pw, *Zi = D.pz + pw; // (property window)
        const double *Xj = Xi + d, *Yj = Yi + d, *Zj = Zi + d;
        const double *Ai = A + (std::int64_t(i0) - LO), *Bi = B + (std::int64_t(i0) - LO);
        const double *Aj = Ai + d, *Bj = Bi + d;
#pragma omp simd
        for (std::size_t z = lo; z < hi; ++z) {
          const std::uint8_t state = st[z];
          const bool ok = state == bond_intact;
          const bool cut = Cut && state == bond_cut;
          const bool present = state != bond_absent;
          const double r0 = Perturbed ? (present ? bl[z] : len_k) : len_k;
          const double dx = Xj[z] - Xi[z], dy = Yj[z] - Yi[z], dz = Zj[z] - Zi[z];
          const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
          const double e = r - r0;
          // a closed crack pushes only while compressed (t = H(-e) t(min(e, 0)))
          const bool carries = ok | (cut & (e < 0.));
          const double ebar = cut ? std::min(e, 0.) : e;
          const double om = Perturbed ? StateLaw::influence(inverse, D.delta, r0) : om_k;
          const double T = StateLaw::pair_force(om, Ai[z] + Aj[z], Bi[z] + Bj[z], ebar, r0);
          const double inv_r = 1. / r;
          double coef = carries ? bV * T * inv_r : 0.;
          if constexpr (Contact) {
            const double dc = Perturbed ? ContactLaw::distance(c_df, c_dmax, r0) : dk;
            const double kc = Uniform ? c_kb : bc[z] * kc_scale;
            const double pen = dc - r;
            coef -= (present & (pen > 0.)) ? kc * pen * inv_r : 0.;
          }
          const double gx = coef * dx, gy = coef * dy, gz = coef * dz;
          FX[z] += gx;
          FY[z] += gy;
          FZ[z] += gz;
          TX[z] -= gx;
          TY[z] -= gy;
          TZ[z] -= gz;
        }
      }
      for (std::size_t q = 0; q < slab; ++q) {
        const std::size_t w = i0 + q - D.bond_lo;
        D.ax[w] = FX[q] + bx[q];
        D.ay[w] = FY[q] + by[q];
        D.az[w] = FZ[q] + bz[q];
      }
    }
    add_reactions_and_divide_by_density(D, b);
  }
}

template <bool U, bool P, bool Cut>
void lps_with_contact(const KernelData& d, const KernelBody& b) {
  lps_dilatation<U, P, Cut>(d, b);
  if (d.contact)
    lps_pair_forces<U, P, true, Cut>(d, b);
  else
    lps_pair_forces<U, P, false, Cut>(d, b);
}

template <bool U, bool P> void lps_with_cut(const KernelData& d, const KernelBody& b) {
  if (b.has_cut)
    lps_with_contact<U, P, true>(d, b);
  else
    lps_with_contact<U, P, false>(d, b);
}

} // namespace

void state_forces(const KernelData& d, const KernelBody& b) {
  if (d.uniform && !d.perturbed)
    lps_with_cut<true, false>(d, b);
  else if (d.uniform)
    lps_with_cut<true, true>(d, b);
  else if (!d.perturbed)
    lps_with_cut<false, false>(d, b);
  else
    lps_with_cut<false, true>(d, b);
}

} // namespace periscale::peridynamics::PERISCALE_KERNEL_ISA

// The bond force kernel, included once per instruction set by kernel_<isa>.cc, which defines
// PERISCALE_KERNEL_ISA (the namespace) first; the build gives each such file its own -march.
// Physics comes only from bond_models.h (BondLaw, ContactLaw, closed_crack_stretch).
//
// Each bond is computed once, from its end with the lexicographically positive offset (the
// stencil is in lexicographic order, so the forward offsets are the upper half and the reverse
// of offset k is K - 1 - k), and its force goes to both ends (Newton's third law); both ends'
// copies of the bond state are written. Work unit: a slab ix (ny * nz nodes,
// contiguous). For offset k the slab's nodes q and their neighbours q + d are two contiguous
// runs; lanes whose z + dz leaves the row wrap into the next row and are exactly the bonds
// flagged absent, so the masks remove them. The plastic stretch (and a heterogeneous body's c
// and s_y) is stored once per bond, in the forward end's row (System::pair_slot). Reactions land in
// the same slab (a local buffer) or in slab ix + m, m = 1..R (a global buffer per m, written only
// by slab ix - m). A node's force is then ((own + same-slab reactions) + reactions from m = 1) +
// ... + m = R, the same order whatever the number of threads.
//
// Branch-free by construction: every conditional is a select of two computed values or a masked
// store (the bond state and plastic stretch are written only where they change: most bonds keep
// theirs, and a cache line not written is not written back), masks are
// joined with bitwise & (never &&). The earlier form `(state != absent && r < d) ? ... : 0`
// (a byte compare and a double compare joined by && inside `omp simd`) was miscompiled by
// GCC 12.2 at 512-bit vector width (one lane received ~1e256 on perturbed lattices).
// bond_models.h first: it opens the ISA namespace as an inline namespace
#include "periscale/peridynamics/bond_models.h"
// (bond_models.h opens the ISA namespace as inline: it must come before bond_kernel.h)
#include "bond_kernel.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace periscale::peridynamics::PERISCALE_KERNEL_ISA {

namespace {

// The slab's lanes [lo, hi) that have a neighbour at in-slab offset `shift` (either sign); false
// when none has (thin bodies).
inline bool lane_range(long shift, std::size_t slab, std::size_t& lo, std::size_t& hi) {
  const long lo_l = std::max(0L, -shift), hi_l = std::min(long(slab), long(slab) - shift);
  if (hi_l <= lo_l) return false;
  lo = std::size_t(lo_l);
  hi = std::size_t(hi_l);
  return true;
}

// Inside the force kernels' parallel region, after every slab is done (the implicit barrier of
// the slab loop): add the reactions from the slabs behind, in order, leave the buffers zero for
// the next step, and divide by rho. A node's force is ((own + same-slab reactions) + reactions
// from m = 1) + ... + m = R, whatever the number of threads.
// The half-bond pass computes slabs [force_begin(b, R), b.own_end).
inline std::size_t force_begin(const KernelBody& b, std::size_t R) {
  return b.own_begin > R ? b.own_begin - R : 0;
}

inline void add_reactions_and_divide_by_density(const KernelData& D, const KernelBody& b) {
  const std::size_t NB = D.bond_stride, R = D.reaction_slabs, slab = b.ny * b.nz;
  const std::int64_t LO = std::int64_t(D.bond_lo);
  double* const G = D.reaction; // [m][component][node of the bond window]
  // reactions reach up to R slabs past the last computed one: those buffers are only cleared
  const std::int64_t first = std::int64_t(b.first + force_begin(b, R) * slab),
                     computed = std::int64_t(b.first + b.own_end * slab),
                     last = std::int64_t(b.first + std::min(b.nx, b.own_end + R) * slab);
#pragma omp for schedule(static)
  for (std::int64_t i = first; i < last; ++i) {
    const std::int64_t w = i - LO;
    double f[3] = {D.ax[w], D.ay[w], D.az[w]};
    for (std::size_t m = 0; m < R; ++m)
      for (std::size_t c = 0; c < 3; ++c) {
        double& g = G[std::int64_t((m * 3 + c) * NB) + i - LO];
        f[c] += g;
        g = 0.;
      }
    if (i >= computed) continue;
    const double inv_rho = D.active[i] ? D.inv_density[w] : 0.;
    D.ax[w] = f[0] * inv_rho;
    D.ay[w] = f[1] * inv_rho;
    D.az[w] = f[2] * inv_rho;
  }
}

template <BondModel M, bool Uniform, bool Perturbed, bool Contact, bool Cut, bool Asymmetric>
void kernel(const KernelData& D, const KernelBody& b) {
  using Law = BondLaw<M>;
  const std::size_t K = D.K, NB = D.bond_stride;
  const std::int64_t LO = std::int64_t(D.bond_lo), PLO = std::int64_t(D.property_lo);
  const std::size_t nx = b.nx, ny = b.ny, nz = b.nz;
  const double cb = b.micromodulus, s0b = b.critical_stretch, syb = b.yield_stretch;
  const double yc = b.compressive_yield_ratio, sycb = yc * syb; // compression plateau s_yc
  const double* X = D.px;
  const double* Y = D.py;
  const double* Z = D.pz;
  const double* s0n = D.critical_stretch;
  const double w_min = StrengthMixing::weight_of_minimum(D.minimum_strength_rule);
  const double c_df = D.contact_distance_factor, c_dmax = D.contact_max_distance;
  const double c_kb = ContactLaw::stiffness(D.contact_factor, cb, D.volume, D.delta);
  const std::size_t slab = ny * nz;
  double* const G = D.reaction; // [m - 1][component][node of the bond window]
#pragma omp parallel
  {
    std::vector<double> fx(slab), fy(slab), fz(slab), bx(slab), by(slab), bz(slab);
#pragma omp for schedule(static)
    for (std::int64_t sx = std::int64_t(force_begin(b, D.reaction_slabs));
         sx < std::int64_t(b.own_end); ++sx) {
      const std::size_t i0 = b.first + std::size_t(sx) * slab; // node (ix, 0, 0)
      for (auto* v : {&fx, &fy, &fz, &bx, &by, &bz}) std::fill(v->begin(), v->end(), 0.);
      double* __restrict FX = fx.data();
      double* __restrict FY = fy.data();
      double* __restrict FZ = fz.data();
      // A slab behind the owned ones is recomputed only for its bonds into owned slabs (their
      // reactions, and the owned end's copies of state and plastic stretch); a bond between two
      // halo nodes is its owner's alone. The forward offsets are in lexicographic order, so
      // those bonds are the offsets from k_first on. Saves 113 of the 183 recomputed
      // slab-offsets at horizon 3h (a rank cut costs 1.15 slabs of bonds instead of 3).
      std::size_t k_first = K / 2;
      if (std::size_t(sx) < b.own_begin)
        while (k_first < K && std::size_t(sx) + std::size_t(D.offset[k_first][0]) < b.own_begin)
          ++k_first;
      for (std::size_t k = k_first; k < K; ++k) {
        const auto& o = D.offset[k];
        const long jx = long(sx) + o[0]; // o[0] >= 0 for forward offsets
        if (jx >= long(nx)) continue;
        const long shift = long(o[1]) * long(nz) + o[2]; // within-slab offset of the neighbour
        std::size_t lo, hi;
        if (!lane_range(shift, slab, lo, hi)) continue;
        const std::int64_t d = b.linear_offset[k];
        const std::size_t kr = K - 1 - k; // the same bond seen from node j
        const std::int64_t w = std::int64_t(k * NB) + std::int64_t(i0) - LO; // bond window
        // the once-per-bond arrays (plastic stretch, c, s_y): row k - K / 2 (System::pair_slot)
        const std::int64_t w_pair = std::int64_t((k - K / 2) * NB) + std::int64_t(i0) - LO;
        std::uint8_t* __restrict st = D.bond_state + (std::int64_t(k * NB) - LO) + i0;
        std::uint8_t* __restrict st_r =
            D.bond_state + (std::int64_t(kr * NB) - LO) + std::int64_t(i0) + d;
        double* __restrict sp = Law::has_plastic_stretch ? D.plastic_stretch + w_pair : nullptr;
        const double* bc = Uniform ? nullptr : D.bond_c + w_pair;
        const double* bsy = Uniform ? nullptr : D.bond_sy + w_pair;
        const double* bl = Perturbed ? D.bond_length + w : nullptr;
        double* __restrict TX;
        double* __restrict TY;
        double* __restrict TZ;
        if (o[0] == 0) { // reactions: TX[z] is node j's accumulator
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
        const double wk = cb * D.volume_factor[k] * D.micromodulus_factor[k] * D.volume;
        const double len_k = D.length[k], inv_len = 1. / len_k;
        const double dk = ContactLaw::distance(c_df, c_dmax, len_k);
        // a heterogeneous row holds c g_ij beta g_k V: contact takes c alone
        const double kc_scale = ContactLaw::per_bond_row(
            D.contact_factor, D.volume_factor[k] * D.micromodulus_factor[k], D.delta);
        const double* Xi = X + (std::int64_t(i0) - PLO); // (property window)
        const double* Yi = Y + (std::int64_t(i0) - PLO);
        const double* Zi = Z + (std::int64_t(i0) - PLO);
        const double* Xj = Xi + d;
        const double* Yj = Yi + d;
        const double* Zj = Zi + d;
        const double* s0i = s0n + (std::int64_t(i0) - PLO);
        const double* s0j = s0i + d;
        // The next offset's plastic stretch, from memory while this one computes: 10.5 -> 9.8 ms
        // per step (paper problem, 2 threads, medians of 3). Two offsets ahead measured the same;
        // prefetching the bond state too made elastic-brittle slower (6.8 -> 7.3 ms).
        if constexpr (Law::has_plastic_stretch)
          if (k + 1 < K)
            for (std::size_t z = lo; z < hi; z += 8) __builtin_prefetch(sp + NB + z, 1, 0);
#pragma omp simd
        for (std::size_t z = lo; z < hi; ++z) {
          const std::uint8_t state = st[z];
          const bool ok = state == bond_intact;
          const bool cut = Cut && state == bond_cut; // closed-crack bonds exist
          const bool present = state != bond_absent;
          // absent lanes may have a zero reference length: use the lattice one there
          const double r0 = Perturbed ? (present ? bl[z] : len_k) : len_k;
          const double dx = Xj[z] - Xi[z], dy = Yj[z] - Yi[z], dz = Zj[z] - Zi[z];
          const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
          const double s = Perturbed ? (r - r0) / r0 : r * inv_len - 1.; // stretch
          // minimum or arithmetic rule as an exact 0/1 blend (keeps the loop branch-free)
          const double s0 = Uniform ? s0b : StrengthMixing::blend(s0i[z], s0j[z], w_min);
          const bool fails = BondFailure::fails(ok, s, s0);
          const bool carries = (ok & !fails) | cut;
          const std::uint8_t next = fails ? bond_broken : state;
          if (next != state) { // masked stores, as the plastic stretch's below
            st[z] = next;
            st_r[z] = next;
          }
          const double sy = Uniform ? syb : bsy[z];
          const double syc = !Asymmetric ? sy : Uniform ? sycb : yc * bsy[z];
          double p = 0.;
          if constexpr (Law::has_plastic_stretch) {
            const double p0 = sp[z];
            const double pn = Law::plastic_update(cut ? std::min(s, p0) : s, sy, syc, p0);
            p = carries ? pn : p0;
            if (p != p0) sp[z] = p; // a masked store: unchanged lines are not written back
          }
          const double s_eff = cut ? closed_crack_stretch(s, p) : s;
          const double e = Law::elastic_stretch(s_eff, sy, syc, p);
          const double w = Uniform ? wk : bc[z];
          const double inv_r = 1. / r; // coincident nodes: NaN, stopped by check_state
          double coef = carries ? w * e * inv_r : 0.;
          if constexpr (Contact) {
            const double dc = Perturbed ? ContactLaw::distance(c_df, c_dmax, r0) : dk;
            const double kc = Uniform ? c_kb : bc[z] * kc_scale;
            // ContactLaw's k (d - r)+ written as one select of a bitwise-and mask: measured
            // 15 % faster than max(d - r, 0) selected by `present`, and unlike `&&` (see the
            // file comment) compiled correctly at every width (KernelVsScalar tests)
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
      for (std::size_t q = 0; q < slab; ++q) { // force density, divided by rho below
        const std::size_t w = i0 + q - D.bond_lo;
        D.ax[w] = FX[q] + bx[q];
        D.ay[w] = FY[q] + by[q];
        D.az[w] = FZ[q] + bz[q];
      }
    }
    add_reactions_and_divide_by_density(D, b);
  }
}

// Closed-crack handling costs ~10 % of the step (measured: 9.8 vs 8.8 ms, paper problem, contact
// off): compiled in only where a body has cut bonds.
// The compressive yield ratio is a compile-time variant too: carrying s_yc = r s_y as a second
// plateau in the symmetric case cost 12 % of the microplastic step at AVX-512 width (measured:
// 18.1 vs 20.4 ms, paper problem, 2 threads; AVX2 unchanged).
template <BondModel M, bool U, bool P, bool C, bool A>
void with_cut(const KernelData& d, const KernelBody& b) {
  if (b.has_cut)
    kernel<M, U, P, C, true, A>(d, b);
  else
    kernel<M, U, P, C, false, A>(d, b);
}

template <BondModel M, bool U, bool P, bool C>
void with_asymmetry(const KernelData& d, const KernelBody& b) {
  constexpr bool yields = M == BondModel::microelastic || M == BondModel::microplastic;
  if constexpr (yields) {
    if (b.compressive_yield_ratio != 1.) return with_cut<M, U, P, C, true>(d, b);
  }
  with_cut<M, U, P, C, false>(d, b);
}

template <BondModel M, bool U, bool P> void with_contact(const KernelData& d, const KernelBody& b) {
  if (d.contact)
    with_asymmetry<M, U, P, true>(d, b);
  else
    with_asymmetry<M, U, P, false>(d, b);
}

template <BondModel M> void with_flags(const KernelData& d, const KernelBody& b) {
  if (d.uniform && !d.perturbed)
    with_contact<M, true, false>(d, b);
  else if (d.uniform)
    with_contact<M, true, true>(d, b);
  else if (!d.perturbed)
    with_contact<M, false, false>(d, b);
  else
    with_contact<M, false, true>(d, b);
}

} // namespace

void bond_forces(const KernelData& d, const KernelBody& b) {
  switch (d.model) {
  case BondModel::elastic_brittle:
    return with_flags<BondModel::elastic_brittle>(d, b);
  case BondModel::microelastic:
    return with_flags<BondModel::microelastic>(d, b);
  case BondModel::microplastic:
    return with_flags<BondModel::microplastic>(d, b);
  case BondModel::lps: // state-based: two passes (state_kernel.inc)
    return state_forces(d, b);
  }
}

} // namespace periscale::peridynamics::PERISCALE_KERNEL_ISA

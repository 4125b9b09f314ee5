#pragma once
// The constitutive laws, one small object per model (CabanaPD's force_models/ style): the
// bond-based laws (BondLaw<M>), the state-based linear peridynamic solid (StateLaw), the strength
// of a heterogeneous pair (StrengthMixing), the failure test (BondFailure) and the contact
// (ContactLaw). The force, the energy, the stiffness the stable step uses and the wave speed come
// from here and nowhere else: the force loops (bond_kernel.inc, state_kernel.inc),
// System::energies(), the stable time step and System::predicted_wave_speed() call these.
//
// Notation (paper eq. (33), Fig. 6): s stretch, s_y yield stretch in tension, s_yc in
// compression (Fig. 6 is symmetric, s_yc = s_y; Material::compressive_yield_ratio sets
// s_yc / s_y), p plastic stretch (microplastic only; 0 otherwise), c the bond's micromodulus (the
// caller folds in beta V and corrections). The pairwise force density along the bond is f = c e, e
// the elastic part of the stretch; its micropotential is w = c |xi| phi(s) with phi'(s) = e(s)
// (Silling 2000).
//
// These functions are compiled into kernels for several instruction sets (kernel_*.cc). Each
// such file defines PERISCALE_KERNEL_ISA before including this header, so every copy lives in
// its own inline namespace and the linker can never mix an AVX-512 copy into baseline code.
#include "periscale/peridynamics/material.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#ifndef PERISCALE_KERNEL_ISA
#define PERISCALE_KERNEL_ISA isa_default
#endif

namespace periscale::peridynamics {

// Bond states (one byte per bond end, both ends hold the same value).
constexpr std::uint8_t bond_intact = 0;
constexpr std::uint8_t bond_broken = 1; // failed in tension: no force (contact only)
constexpr std::uint8_t bond_absent = 2; // outside the body or a removed node: no bond at all
// Pre-cut joint face, a closed crack (paper Sec. 6.1: "a planar surface across which bonds are
// broken initially"): counted as broken for damage and fragments, carries no tension, but
// still carries compression through the bond law (see JointCompression). Never heals.
constexpr std::uint8_t bond_cut = 3;

inline namespace PERISCALE_KERNEL_ISA {

template <BondModel M> struct BondLaw;

// Linear to failure (PMB; LAMMPS peri/pmb): e = s.
template <> struct BondLaw<BondModel::elastic_brittle> {
  static constexpr bool has_plastic_stretch = false;
  static double plastic_update(double, double, double, double p) { return p; }
  static double elastic_stretch(double s, double, double, double) { return s; }
  static double potential(double s, double, double, double) { return 0.5 * s * s; }
};

// Plateau at s_y and -s_yc, reversible (unloads along the loading curve):
// e = clamp(s, -s_yc, s_y), phi = s^2/2 inside, b |s| - b^2/2 outside with b = s_y (tension) or
// s_yc (compression): path independent.
template <> struct BondLaw<BondModel::microelastic> {
  static constexpr bool has_plastic_stretch = false;
  static double plastic_update(double, double, double, double p) { return p; }
  static double elastic_stretch(double s, double sy, double syc, double) {
    return std::max(-syc, std::min(s, sy));
  }
  static double potential(double s, double sy, double syc, double) {
    const double a = s < 0. ? -s : s, b = s < 0. ? syc : sy;
    return a <= b ? 0.5 * s * s : b * a - 0.5 * b * b;
  }
};

// Plateau at s_y and -s_yc that keeps its plastic stretch p on unloading (Fig. 6):
// p <- clamp(p, s - s_y, s + s_yc), e = s - p in [-s_yc, s_y]; phi = (s - p)^2 / 2 is the
// stored (recoverable) energy at the current p; what yielding dissipates is not in it.
template <> struct BondLaw<BondModel::microplastic> {
  static constexpr bool has_plastic_stretch = true;
  static double plastic_update(double s, double sy, double syc, double p) {
    return std::max(s - sy, std::min(p, s + syc));
  }
  static double elastic_stretch(double s, double, double, double p) { return s - p; }
  static double potential(double s, double, double, double p) { return 0.5 * (s - p) * (s - p); }
};

// A pre-cut (closed-crack) bond acts like the intact law evaluated at min(s, p): compression
// only, no tension, no failure. Force c e(min(s, p)), potential c |xi| phi(min(s, p)).
inline double closed_crack_stretch(double s, double p) {
  return std::min(s, p);
}

// The critical stretch (or yield strength) of a heterogeneous pair, from its two ends
// (bond_rules/critical_stretch, bond_rules/yield): the smaller, or the arithmetic mean. The
// kernels take the blend with weight_of_minimum = 1 or 0, which is exact and branch-free.
struct StrengthMixing {
  static double weight_of_minimum(bool minimum_rule) { return minimum_rule ? 1. : 0.; }
  static double blend(double a, double b, double w_min) {
    return w_min * std::min(a, b) + (1. - w_min) * (0.5 * (a + b));
  }
  static double mixed(double a, double b, bool minimum_rule) {
    return minimum_rule ? std::min(a, b) : 0.5 * (a + b);
  }
};

// Bond failure (paper Sec. 4): an intact bond fails, for good, once its stretch exceeds the
// critical stretch s0; the same decision from bit-identical stretches at both ends.
struct BondFailure {
  static bool fails(bool intact, double s, double s0) { return intact & (s > s0); }
};

// The linear peridynamic solid (LPS; Silling et al. 2007, J. Elast. 88, eqs. (40)-(43)) in terms
// of one bond of node i: reference length r0 = |xi|, extension e = r - r0, influence omega and
// the bond weight w = omega beta V (beta the partial volume, V the node volume):
//   m      = sum_j w r0^2                                  weighted volume (eq. 41)
//   theta  = 3 / m sum_j w r0 e                            dilatation (eq. 42)
//   t_ij   = omega (b_i e + a_i r0), a_i = (3K - 5G) theta / m, b_i = 15 G / m      (eq. 43)
//   W_i    = K theta^2 / 2 + 15 G / (2 m) sum_j w e_d^2,  e_d = e - theta r0 / 3   (eq. 40)
// so that dW_i / de_j = w_j (b_i e_j + a_i r0_j) (StateLaw.ForceIsDerivativeOfEnergy tests it).
// The pair force density along a bond is t_ij + t_ji: pair_force with a_i + a_j and b_i + b_j.
struct StateLaw {
  static double influence(bool inverse_distance, double delta, double r0) {
    return inverse_distance ? delta / r0 : 1.;
  }
  static double weighted_volume_term(double w, double r0) { return w * r0 * r0; }
  static double dilatation_term(double w, double r0, double e) { return w * r0 * e; }
  static double dilatation(double m, double dilatation_sum) {
    return m > 0. ? 3. * dilatation_sum / m : 0.;
  }
  static double a(double K, double G, double theta, double m) {
    return m > 0. ? (3. * K - 5. * G) * theta / m : 0.;
  }
  static double b(double G, double m) { return m > 0. ? 15. * G / m : 0.; }
  static double pair_force(double omega, double a_sum, double b_sum, double e, double r0) {
    return omega * (b_sum * e + a_sum * r0);
  }
  static double deviatoric_extension(double e, double theta, double r0) {
    return e - theta * r0 / 3.;
  }
  // sum_w_ed2 = sum_j w e_d^2
  static double energy_density(double K, double G, double m, double theta, double sum_w_ed2) {
    return 0.5 * K * theta * theta + 7.5 * G / m * sum_w_ed2;
  }
  // The dilatation's share of the stable-step stiffness bound (docs/peridynamics.md): theta_i
  // moves with every bond of i, |d(w_k t_k)/de_l| summed over l is w_k (b + r0_k times this),
  // with S = sum_j w r0.
  static double dilatation_stiffness(double K, double G, double S, double m) {
    return m > 0. ? 3. * std::abs(3. * K - 5. * G) * S / (m * m) : 0.;
  }
  // Uniaxial-strain modulus of the lattice, C11 = K + 15 G / m sum_j w q^2 with
  // q = xi_x^2 / |xi| - |xi| / 3 (sum_w_q2 = that sum).
  static double uniaxial_modulus(double K, double G, double m, double sum_w_q2) {
    return K + 15. * G / m * sum_w_q2;
  }
};

// Short-range contact (Silling & Askari 2005, Sec. 6; LAMMPS pair peri/pmb): between two nodes
// closer than d = min(distance_factor |X_i - X_j|, max_distance_factor h), a repulsive force
// density k (d - r) along the line of centres with k = contact_factor c V / delta; potential
// k (d - r)^2 / 2 per unit volume of each end. The penetration is taken branch-free as
// max(d - r, 0).
struct ContactLaw {
  static double stiffness(double contact_factor, double c, double volume, double delta) {
    return contact_factor * c * volume / delta;
  }
  static double distance(double distance_factor, double max_distance, double reference_length) {
    return std::min(distance_factor * reference_length, max_distance);
  }
  // k from a heterogeneous bond row c_ij g_ij beta V (the kernels' per-bond stiffness): the row
  // times this divides beta out, k = contact_factor c_ij g_ij V / delta
  static double per_bond_row(double contact_factor, double beta, double delta) {
    return contact_factor / (beta * delta);
  }
  static double penetration(double d, double r) { return std::max(d - r, 0.); }
  static double potential(double k, double d, double r) {
    const double q = penetration(d, r);
    return 0.5 * k * q * q;
  }
};

} // namespace PERISCALE_KERNEL_ISA
} // namespace periscale::peridynamics

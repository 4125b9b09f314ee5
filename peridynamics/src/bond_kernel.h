#pragma once
// Internal: what the bond force kernel reads and writes, as plain pointers (no System), so that
// the kernel can be compiled once per instruction set (kernel_generic.cc, kernel_avx2.cc,
// kernel_avx512.cc) and chosen at run time (see select_kernel_isa()).
//
// Data layout (N nodes, K stencil entries; per-bond arrays in per-offset rows over the bond
// window, entry (i, k) at [k * bond_stride + i - bond_lo], NB = bond_stride):
//   px, py, pz [NP]           current positions [m] over the property window, [i - property_lo]
//   ax, ay, az [NB]           out: accelerations [m/s^2] over the bond window, [i - bond_lo]
//   bond_state [K * NB]       bond_intact / bond_broken / bond_absent / bond_cut (both ends)
//   plastic_stretch [K/2 * NB] microplastic only, else null; once per bond: bond (i, k >= K/2) at
//                             [(k - K/2) * bond_stride + i - bond_lo] (System::pair_slot)
//   bond_c, bond_sy [K/2 * NB] heterogeneous media only (c beta V with corrections; s_y), else
//                             null; once per bond, as plastic_stretch
//   bond_length [K * NB]      perturbed lattices only (reference lengths), else null
//   reaction [R * 3 * bond_stride] zero on entry and on exit (half-bond reactions per slab
//                             distance, for the nodes of the bond window)
//   critical_stretch [NP]     per node over the property window, node i at [i - property_lo]
// State-based (LPS, state_kernel.inc) only:
//   bulk_modulus, shear_modulus [NP]  K, G [Pa] (property window, [i - property_lo])
//   weighted_volume [NB]         m over the initial family (System::finalize), [i - bond_lo]
//   dilatation [NB]              out: theta over the bonds that carry force now
//   lps_a, lps_b [NB]            out: (3K - 5G) theta / m and 15 G / m (pair force, pass 2)
#include "periscale/peridynamics/material.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace periscale::peridynamics {

struct KernelBody {
  std::size_t first = 0, nx = 1, ny = 1, nz = 1;
  const std::int64_t* linear_offset = nullptr;                         // [K]
  double micromodulus = 0., critical_stretch = 0., yield_stretch = 0.; // uniform bodies
  double compressive_yield_ratio = 1.; // s_yc / s_y (Material::compressive_yield_ratio)
  bool has_cut = false;                // any bond_cut in this body (closed-crack code path)
  // Slabs [own_begin, own_end) are this rank's (domain decomposition; all of them on one rank).
  // The half-bond pass runs over [own_begin - R, own_end), R = reaction_slabs (the bonds from
  // the slabs behind into the owned ones, and only those, recomputed here exactly as on their
  // owner), the LPS
  // dilatation pass over [own_begin - R, own_end + R); accelerations are exact on owned slabs.
  std::size_t own_begin = 0, own_end = 0;
};

struct KernelData {
  BondModel model = BondModel::microplastic;
  bool uniform = true, perturbed = false, contact = true;
  std::size_t K = 0, reaction_slabs = 0;
  // per-bond arrays (bond_state, plastic_stretch, bond_c, bond_sy, bond_length) hold the nodes
  // [bond_lo, bond_lo + bond_stride) only: entry (i, k) at k * bond_stride + i - bond_lo (row
  // k - K / 2 for the once-per-bond ones)
  std::size_t bond_lo = 0, bond_stride = 0;
  // positions, critical_stretch, bulk_modulus and shear_modulus hold the property window: node
  // i at [i - property_lo] (System::property_window); the lps scratch the bond window:
  // [i - bond_lo]
  std::size_t property_lo = 0;
  const std::array<int, 3>* offset = nullptr;  // [K]
  const double* length = nullptr;              // [K]
  const double* volume_factor = nullptr;       // [K]
  const double* micromodulus_factor = nullptr; // [K] bond-based profile g_k (lattice.h)
  const double *px = nullptr, *py = nullptr, *pz = nullptr;
  double *ax = nullptr, *ay = nullptr, *az = nullptr;
  std::uint8_t* bond_state = nullptr;
  double* plastic_stretch = nullptr;
  const double *bond_c = nullptr, *bond_sy = nullptr, *bond_length = nullptr;
  const double* critical_stretch = nullptr; // per node: property window
  const std::uint8_t* active = nullptr;
  const double* inv_density = nullptr; // over the bond window: [i - bond_lo]
  double* reaction = nullptr;
  double volume = 0., delta = 0.;
  bool minimum_strength_rule = true; // critical stretch of a pair: min (else arithmetic mean)
  double contact_distance_factor = 0.9, contact_max_distance = 0., contact_factor = 15.;
  // state-based only
  const double *bulk_modulus = nullptr, *shear_modulus = nullptr;
  const double* weighted_volume = nullptr;
  double *dilatation = nullptr, *lps_a = nullptr, *lps_b = nullptr;
  bool influence_inverse_distance = false; // omega = delta / |xi| (else 1)
};

enum class KernelIsa { generic, avx2, avx512 };
inline constexpr NameTable<KernelIsa, 3> kernel_isa_names{
    {{{KernelIsa::generic, "generic"}, {KernelIsa::avx2, "avx2"}, {KernelIsa::avx512, "avx512"}}}};
std::string to_string(KernelIsa);
// The instruction set the kernel runs with: the best one this CPU supports, unless the
// environment variable PERISCALE_KERNEL_ISA (generic | avx2 | avx512) asks for another (an
// unsupported request is an error).
KernelIsa select_kernel_isa();

namespace isa_generic {
void bond_forces(const KernelData& d, const KernelBody& b);
void state_forces(const KernelData& d, const KernelBody& b); // LPS (state_kernel.inc)
} // namespace isa_generic
namespace isa_avx2 {
void bond_forces(const KernelData& d, const KernelBody& b);
void state_forces(const KernelData& d, const KernelBody& b); // LPS (state_kernel.inc)
} // namespace isa_avx2
namespace isa_avx512 {
void bond_forces(const KernelData& d, const KernelBody& b);
void state_forces(const KernelData& d, const KernelBody& b); // LPS (state_kernel.inc)
} // namespace isa_avx512

} // namespace periscale::peridynamics

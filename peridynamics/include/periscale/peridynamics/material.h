#pragma once
// Proportional microelastic (plastic) bond-based peridynamic materials, paper eq. (33), Fig. 6.
// Physics only (CabanaPD style): constants derived once, the bond force as a small function;
// the loops live in system.cc.
#include "periscale/core/names.h"

#include <string>

namespace periscale::peridynamics {

struct Material {
  std::string name = "granite";
  double density = 2627.;            // [kg/m^3]
  double bulk_modulus = 3.694e10;    // K [Pa]
  double yield_strength = 9.8e6;     // Y [Pa]
  double critical_stretch = 2.56e-4; // s0 [-]
  // Y_c / Y [-]: the bond's compressive yield stretch over its tensile one. Fig. 6 of the paper
  // is symmetric (1, the default). Rock is much stronger in compression than in tension, so a
  // ratio > 1 lets the compressive pulse travel elastically while tension still yields at Y
  // (docs/peridynamics.md, "Compressive yield"). Scales random yield fields alike.
  double compressive_yield_ratio = 1.;
  // G [Pa]: used only by the state-based model (BondModel::lps); bond-based peridynamics fixes
  // Poisson's ratio at 1/4 and takes K alone. Granite: from the measured longitudinal speed
  // 5.33 km/s (paper Sec. 6.2), G = 3/4 (rho c_L^2 - K) = 28.27 GPa (nu = 0.195).
  double shear_modulus = 2.827e10;

  // Table 1 gives the bulk sound speed c_b = sqrt(K / rho) instead of K. G is set to 3K/5
  // (Poisson's ratio 1/4, what bond-based peridynamics implies) until set otherwise.
  static Material from_sound_speed(std::string name, double density, double bulk_sound_speed,
                                   double yield_strength, double critical_stretch);
  static Material westerly_granite();             // Table 1
  static Material steel_4340();                   // Table 1
  void validate(const std::string& prefix) const; // throws InvalidParameter '<prefix>/<field>'
};

enum class BondModel {
  elastic_brittle, // linear in stretch to failure at s0 (PMB; LAMMPS peri/pmb)
  microelastic,    // linear, plateau at the yield force, unloads along the loading curve
  microplastic,    // linear, plateau, keeps its plastic stretch on unloading (Fig. 6)
  // Ordinary state-based linear peridynamic solid (Silling et al. 2007; Peridigm "Elastic",
  // LAMMPS peri/lps): K and G per node, elastic to failure at the critical stretch.
  lps,
};
inline constexpr NameTable<BondModel, 4> bond_model_names{
    {{{BondModel::elastic_brittle, "elastic_brittle"},
      {BondModel::microelastic, "microelastic"},
      {BondModel::microplastic, "microplastic"},
      {BondModel::lps, "lps"}}}};
inline bool is_state_based(BondModel m) {
  return m == BondModel::lps;
}
inline std::string to_string(BondModel m) {
  return bond_model_names.name(m);
}
inline BondModel bond_model_from_string(const std::string& s) {
  return bond_model_names.parse(s, "solver/bond_model");
}

// Micromodulus of the 3D bond-based model calibrated to the bulk modulus by energy equivalence
// under isotropic dilatation: c = 18 K / (pi delta^4) (Silling & Askari 2005, eq. 10).
double micromodulus(double bulk_modulus, double horizon);

// Yield stretch of a bond from the yield strength Y. Derivation (ours, documented in
// docs/peridynamics.md): bond-based peridynamics has Poisson ratio 1/4 (Silling 2000), so
// E = 3K(1 - 2 nu) = 3K/2. Under uniaxial stress sigma the most stretched bond lies along the load
// axis with stretch eps_11 = sigma / E. Setting the first bond yield at sigma = Y gives
// s_y = Y / E = 2 Y / (3 K). Under pure dilatation the same plateau caps the pressure at
// 3 K s_y = 2 Y.
double yield_stretch(double bulk_modulus, double yield_strength);

// G from rho c_L^2 = K + 4 G / 3 (isotropic linear elasticity) [Pa].
double shear_modulus_from_longitudinal_speed(double density, double bulk_modulus,
                                             double longitudinal_speed);

} // namespace periscale::peridynamics

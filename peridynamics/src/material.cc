#include "periscale/peridynamics/material.h"

#include "periscale/core/errors.h"

#include <cmath>
#include <limits>

namespace periscale::peridynamics {

Material Material::from_sound_speed(std::string name, double density, double cb, double Y,
                                    double s0) {
  Material m;
  m.name = std::move(name);
  m.density = density;
  m.bulk_modulus = density * cb * cb;
  m.yield_strength = Y;
  m.critical_stretch = s0;
  m.shear_modulus = 0.6 * m.bulk_modulus; // nu = 1/4, the bond-based value, until set
  return m;
}

double shear_modulus_from_longitudinal_speed(double density, double bulk_modulus,
                                             double longitudinal_speed) {
  // rho c_L^2 = K + 4 G / 3
  return 0.75 * (density * longitudinal_speed * longitudinal_speed - bulk_modulus);
}

Material Material::westerly_granite() {
  Material m = from_sound_speed("westerly_granite", 2627., 3750., 9.8e6, 0.000256);
  m.shear_modulus = shear_modulus_from_longitudinal_speed(m.density, m.bulk_modulus, 5330.);
  return m;
}
Material Material::steel_4340() {
  Material m = from_sound_speed("steel_4340", 7850., 3212., 750e6, 0.11);
  m.shear_modulus = 7.95e10; // handbook AISI 4340: E = 205 GPa, nu = 0.29 (not in Table 1)
  return m;
}

void Material::validate(const std::string& p) const {
  const double inf = std::numeric_limits<double>::infinity();
  require_in_range(p + "/density", density, 0., inf, true, true);
  require_in_range(p + "/bulk_modulus", bulk_modulus, 0., inf, true, true);
  require_in_range(p + "/yield_strength", yield_strength, 0., inf, true, true);
  require_in_range(p + "/critical_stretch", critical_stretch, 0., inf, true, true);
  // bounded so that ratio x s_y stays finite
  require_in_range(p + "/compressive_yield_ratio", compressive_yield_ratio, 0., 1e6, true, false);
  require_in_range(p + "/shear_modulus", shear_modulus, 0., inf, true, true);
}

double micromodulus(double K, double delta) {
  return 18. * K / (M_PI * std::pow(delta, 4));
}

double yield_stretch(double K, double Y) {
  return 2. * Y / (3. * K);
}

} // namespace periscale::peridynamics

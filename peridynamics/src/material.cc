#include "periscale/peridynamics/material.h"

#include "periscale/randomfields/errors.h"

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
  return m;
}

Material Material::westerly_granite() {
  return from_sound_speed("westerly_granite", 2627., 3750., 9.8e6, 0.000256);
}
Material Material::steel_4340() {
  return from_sound_speed("steel_4340", 7850., 3212., 750e6, 0.11);
}

void Material::validate(const std::string& p) const {
  const double inf = std::numeric_limits<double>::infinity();
  require_in_range(p + "/density", density, 0., inf, true, true);
  require_in_range(p + "/bulk_modulus", bulk_modulus, 0., inf, true, true);
  require_in_range(p + "/yield_strength", yield_strength, 0., inf, true, true);
  require_in_range(p + "/critical_stretch", critical_stretch, 0., inf, true, true);
}

double micromodulus(double K, double delta) {
  return 18. * K / (M_PI * std::pow(delta, 4));
}

double yield_stretch(double K, double Y) {
  return 2. * Y / (3. * K);
}

} // namespace periscale::peridynamics

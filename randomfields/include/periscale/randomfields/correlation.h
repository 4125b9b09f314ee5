#pragma once
// Isotropic correlation models rho(r) of wide-sense-stationary Gaussian fields (paper Sec. 2).
// Every model is rho(r) = f(r / scale_length; shape); the model is defined by f alone and
// everything else (correlation length, embedding spectrum) is derived from it.
#include "periscale/core/names.h"

#include <string>

namespace periscale::randomfields {

enum class CorrelationFamily {
  stable,      // powered exponential, eq. (3): exp(-A r^alpha) = exp(-(r/l)^alpha), 0<alpha<=2
  exponential, // exp(-r/l)                        (stable, alpha = 1)
  gaussian,    // exp(-(r/l)^2)                     (stable, alpha = 2)
  matern,      // 2^(1-nu)/Gamma(nu) (sqrt(2 nu) r/l)^nu K_nu(sqrt(2 nu) r/l), nu > 0
  generalized_cauchy, // (1 + (r/l)^alpha)^(-beta/alpha), 0<alpha<=2, beta>0 (Cauchy: 2, 2)
};

inline constexpr NameTable<CorrelationFamily, 5> correlation_family_names{
    {{{CorrelationFamily::stable, "stable"},
      {CorrelationFamily::exponential, "exponential"},
      {CorrelationFamily::gaussian, "gaussian"},
      {CorrelationFamily::matern, "matern"},
      {CorrelationFamily::generalized_cauchy, "generalized_cauchy"}}}};
inline std::string to_string(CorrelationFamily f) {
  return correlation_family_names.name(f);
}
inline CorrelationFamily correlation_family_from_string(const std::string& s) {
  return correlation_family_names.parse(s, "correlation/model");
}

struct CorrelationModel {
  CorrelationFamily family = CorrelationFamily::stable;
  double scale_length = 1.; // l [m]; for the stable model A = l^(-alpha)
  double alpha = 1.;        // stable / generalized-Cauchy exponent
  double beta = 2.;         // generalized-Cauchy tail exponent (l_c finite only for beta > 1)
  double nu = 0.5;          // Matern smoothness

  // Normalized covariance rho(r), r >= 0 in metres. rho(0) = 1.
  double operator()(double r) const;
  // Paper eq. (4): l_c = int_0^inf rho(r) dr [m], by adaptive quadrature (GSL qagiu).
  // Throws InvalidParameter if the integral diverges (generalized Cauchy with beta <= 1).
  double correlation_length() const;
  // Closed form of l_c where one exists (stable: Gamma(1+1/alpha)/A^(1/alpha); Matern; Cauchy);
  // returns NaN otherwise. Used to check the quadrature.
  double correlation_length_closed_form() const;
  // Stable model's A = l^(-alpha) (m^-alpha).
  double stable_A() const;
  void validate() const; // throws InvalidParameter naming 'correlation/<param>'
  std::string describe() const;

  // Builders: shape parameters plus either the scale length, A (stable only) or l_c.
  static CorrelationModel stable_from_A(double A, double alpha);
  static CorrelationModel with_scale_length(CorrelationModel shape, double scale_length);
  static CorrelationModel with_correlation_length(CorrelationModel shape, double l_c);
};

} // namespace periscale::randomfields

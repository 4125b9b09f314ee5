#pragma once
// One-point (marginal) transforms of a standard Gaussian field: translation fields
// X(x) = F^-1(Phi(Z(x))) with the target distribution function F. The translation changes the
// correlation of X away from that of Z (except for the Gaussian marginal); statistics of X are
// measured, not assumed.
#include "periscale/core/names.h"

#include <span>
#include <string>

namespace periscale::randomfields {

enum class MarginalKind { gaussian, weibull, lognormal, uniform };
inline constexpr NameTable<MarginalKind, 4> marginal_kind_names{
    {{{MarginalKind::gaussian, "gaussian"},
      {MarginalKind::weibull, "weibull"},
      {MarginalKind::lognormal, "lognormal"},
      {MarginalKind::uniform, "uniform"}}}};
inline std::string to_string(MarginalKind k) {
  return marginal_kind_names.name(k);
}
inline MarginalKind marginal_kind_from_string(const std::string& s) {
  return marginal_kind_names.parse(s, "marginal/distribution");
}

struct Marginal {
  MarginalKind kind = MarginalKind::gaussian;
  double mean = 0., sd = 1.;                     // gaussian, lognormal (of X itself)
  double weibull_shape = 1., weibull_scale = 1.; // m and K0: F(x) = 1 - exp(-(x/K0)^m)
  double lower = 0., upper = 1.;                 // uniform

  static Marginal gaussian(double mean, double sd);
  static Marginal weibull(double shape_m, double scale_K0);
  // Scale from the mean: K0 = mean / Gamma(1 + 1/m).
  static Marginal weibull_with_mean(double shape_m, double mean);
  static Marginal lognormal(double mean, double sd);
  static Marginal uniform(double lower, double upper);

  double transform(double z) const; // z ~ N(0,1) -> X
  void apply(std::span<double> values) const;
  double distribution_mean() const;
  double distribution_sd() const;
  double cdf(double x) const;
  void validate() const; // throws InvalidParameter naming 'marginal/<param>'
  std::string describe() const;
};

// The paper's "RVs/1000" case: keep the mean, divide the fluctuation: x <- mean + (x - mean)/f.
void scale_fluctuation(std::span<double> values, double mean, double factor);

} // namespace periscale::randomfields

#include "periscale/randomfields/marginal.h"

#include "periscale/core/errors.h"
#include "periscale/randomfields/rng.h"

#include <cmath>
#include <limits>

namespace periscale::randomfields {

namespace {
constexpr double inf = std::numeric_limits<double>::infinity();
}

Marginal Marginal::gaussian(double mean, double sd) {
  Marginal m;
  m.kind = MarginalKind::gaussian;
  m.mean = mean;
  m.sd = sd;
  m.validate();
  return m;
}
Marginal Marginal::weibull(double shape, double scale) {
  Marginal m;
  m.kind = MarginalKind::weibull;
  m.weibull_shape = shape;
  m.weibull_scale = scale;
  m.validate();
  return m;
}
Marginal Marginal::weibull_with_mean(double shape, double mean) {
  require_in_range("marginal/weibull_shape", shape, 0., inf, true, true);
  require_in_range("marginal/mean", mean, 0., inf, true, true);
  return weibull(shape, mean / std::tgamma(1. + 1. / shape));
}
Marginal Marginal::lognormal(double mean, double sd) {
  Marginal m;
  m.kind = MarginalKind::lognormal;
  m.mean = mean;
  m.sd = sd;
  m.validate();
  return m;
}
Marginal Marginal::uniform(double lower, double upper) {
  Marginal m;
  m.kind = MarginalKind::uniform;
  m.lower = lower;
  m.upper = upper;
  m.validate();
  return m;
}

void Marginal::validate() const {
  switch (kind) {
  case MarginalKind::gaussian:
    require_in_range("marginal/mean", mean, -inf, inf, true, true);
    require_in_range("marginal/sd", sd, 0., inf, false, true);
    break;
  case MarginalKind::weibull:
    require_in_range("marginal/weibull_shape", weibull_shape, 0., inf, true, true);
    require_in_range("marginal/weibull_scale", weibull_scale, 0., inf, true, true);
    break;
  case MarginalKind::lognormal:
    require_in_range("marginal/mean", mean, 0., inf, true, true);
    require_in_range("marginal/sd", sd, 0., inf, false, true);
    break;
  case MarginalKind::uniform:
    require_in_range("marginal/lower", lower, -inf, inf, true, true);
    require_in_range("marginal/upper", upper, lower, inf, true, true);
    break;
  }
}

double Marginal::transform(double z) const {
  switch (kind) {
  case MarginalKind::gaussian:
    return mean + sd * z;
  case MarginalKind::weibull:
    // F^-1(Phi(z)) = K0 (-ln(1 - Phi(z)))^(1/m), with 1 - Phi(z) taken as the upper tail so
    // that large z keeps its precision.
    return weibull_scale * std::pow(-std::log(normal_upper_tail(z)), 1. / weibull_shape);
  case MarginalKind::lognormal: {
    // X = exp(mu + s z) with E[X] = mean and SD[X] = sd.
    const double s2 = std::log1p((sd * sd) / (mean * mean));
    return std::exp(std::log(mean) - 0.5 * s2 + std::sqrt(s2) * z);
  }
  case MarginalKind::uniform:
    return lower + (upper - lower) * normal_cdf(z);
  }
  return NAN;
}

void Marginal::apply(std::span<double> values) const {
  validate();
  for (double& v : values) v = transform(v);
}

double Marginal::distribution_mean() const {
  switch (kind) {
  case MarginalKind::gaussian:
  case MarginalKind::lognormal:
    return mean;
  case MarginalKind::weibull:
    return weibull_scale * std::tgamma(1. + 1. / weibull_shape);
  case MarginalKind::uniform:
    return 0.5 * (lower + upper);
  }
  return NAN;
}

double Marginal::distribution_sd() const {
  switch (kind) {
  case MarginalKind::gaussian:
  case MarginalKind::lognormal:
    return sd;
  case MarginalKind::weibull: {
    const double g1 = std::tgamma(1. + 1. / weibull_shape);
    const double g2 = std::tgamma(1. + 2. / weibull_shape);
    return weibull_scale * std::sqrt(std::max(0., g2 - g1 * g1));
  }
  case MarginalKind::uniform:
    return (upper - lower) / std::sqrt(12.);
  }
  return NAN;
}

double Marginal::cdf(double x) const {
  switch (kind) {
  case MarginalKind::gaussian:
    return sd > 0 ? normal_cdf((x - mean) / sd) : (x >= mean ? 1. : 0.);
  case MarginalKind::weibull:
    return x <= 0 ? 0. : -std::expm1(-std::pow(x / weibull_scale, weibull_shape));
  case MarginalKind::lognormal: {
    if (x <= 0) return 0.;
    const double s2 = std::log1p((sd * sd) / (mean * mean));
    return normal_cdf((std::log(x) - (std::log(mean) - 0.5 * s2)) / std::sqrt(s2));
  }
  case MarginalKind::uniform:
    return x <= lower ? 0. : x >= upper ? 1. : (x - lower) / (upper - lower);
  }
  return NAN;
}

std::string Marginal::describe() const {
  switch (kind) {
  case MarginalKind::gaussian:
    return "gaussian(mean=" + format_double(mean) + ", sd=" + format_double(sd) + ")";
  case MarginalKind::weibull:
    return "weibull(m=" + format_double(weibull_shape) + ", K0=" + format_double(weibull_scale) +
           ")";
  case MarginalKind::lognormal:
    return "lognormal(mean=" + format_double(mean) + ", sd=" + format_double(sd) + ")";
  case MarginalKind::uniform:
    return "uniform(" + format_double(lower) + ", " + format_double(upper) + ")";
  }
  return "?";
}

void scale_fluctuation(std::span<double> values, double mean, double factor) {
  require_in_range("marginal/fluctuation_divisor", factor, 0., inf, true, true);
  for (double& v : values) v = mean + (v - mean) / factor;
}

} // namespace periscale::randomfields

#include "periscale/randomfields/correlation.h"

#include "periscale/core/errors.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_sf_bessel.h>

#include <cmath>
#include <limits>
#include <memory>

namespace periscale::randomfields {

double CorrelationModel::operator()(double r) const {
  const double t = std::abs(r) / scale_length;
  switch (family) {
  case CorrelationFamily::stable:
    // the two common exponents without pow(): this fills embedding tables of 10^6..10^7 entries
    if (alpha == 1.) return std::exp(-t);
    if (alpha == 2.) return std::exp(-t * t);
    return std::exp(-std::pow(t, alpha));
  case CorrelationFamily::exponential:
    return std::exp(-t);
  case CorrelationFamily::gaussian:
    return std::exp(-t * t);
  case CorrelationFamily::matern: {
    if (t == 0.) return 1.;
    const double z = std::sqrt(2. * nu) * t;
    if (z > 700.) return 0.; // K_nu underflows; rho < 1e-300
    // rho = 2^(1-nu)/Gamma(nu) z^nu K_nu(z); scaled Bessel avoids overflow of the pieces.
    const double lnk = gsl_sf_bessel_lnKnu(nu, z);
    return std::exp((1. - nu) * std::log(2.) - std::lgamma(nu) + nu * std::log(z) + lnk);
  }
  case CorrelationFamily::generalized_cauchy:
    return std::pow(1. + std::pow(t, alpha), -beta / alpha);
  }
  return 0.;
}

void CorrelationModel::validate() const {
  const double inf = std::numeric_limits<double>::infinity();
  require_in_range("correlation/scale_length", scale_length, 0., inf, true, true);
  switch (family) {
  case CorrelationFamily::stable:
    require_in_range("correlation/alpha", alpha, 0., 2., true, false);
    break;
  case CorrelationFamily::generalized_cauchy:
    require_in_range("correlation/alpha", alpha, 0., 2., true, false);
    require_in_range("correlation/beta", beta, 0., inf, true, true);
    break;
  case CorrelationFamily::matern:
    require_in_range("correlation/nu", nu, 0., 100., true);
    break;
  default:
    break;
  }
}

double CorrelationModel::stable_A() const {
  const double a = family == CorrelationFamily::stable        ? alpha
                   : family == CorrelationFamily::exponential ? 1.
                   : family == CorrelationFamily::gaussian    ? 2.
                                                              : NAN;
  return std::pow(scale_length, -a);
}

double CorrelationModel::correlation_length_closed_form() const {
  switch (family) {
  case CorrelationFamily::stable:
    return scale_length * std::tgamma(1. + 1. / alpha);
  case CorrelationFamily::exponential:
    return scale_length;
  case CorrelationFamily::gaussian:
    return scale_length * std::sqrt(M_PI) / 2.;
  case CorrelationFamily::matern:
    // int_0^inf rho = l sqrt(pi) Gamma(nu + 1/2) / (sqrt(2 nu) Gamma(nu))
    return scale_length * std::sqrt(M_PI) * std::exp(std::lgamma(nu + 0.5) - std::lgamma(nu)) /
           std::sqrt(2. * nu);
  case CorrelationFamily::generalized_cauchy:
    if (alpha == 2. && beta == 2.) return scale_length * M_PI / 2.;
    return NAN;
  }
  return NAN;
}

double CorrelationModel::correlation_length() const {
  validate();
  if (family == CorrelationFamily::generalized_cauchy && beta <= 1.)
    throw InvalidParameter("correlation/beta", format_double(beta), "(1, inf) for a finite l_c",
                           "the correlation length integral diverges for beta <= 1");
  // Integrate in t = r / l, then scale: l_c = l * int_0^inf f(t) dt.
  struct Ctx {
    CorrelationModel m;
  } ctx{*this};
  ctx.m.scale_length = 1.;
  gsl_function F;
  F.function = [](double t, void* p) { return static_cast<Ctx*>(p)->m(t); };
  F.params = &ctx;
  std::unique_ptr<gsl_integration_workspace, decltype(&gsl_integration_workspace_free)> ws(
      gsl_integration_workspace_alloc(2000), gsl_integration_workspace_free);
  gsl_error_handler_t* old = gsl_set_error_handler_off();
  double head = 0., tail = 0., err = 0.;
  // Split at t = 1 so the (possibly singular-derivative) origin and the tail are handled apart.
  int s1 = gsl_integration_qags(&F, 0., 1., 0., 1e-12, 2000, ws.get(), &head, &err);
  int s2 = gsl_integration_qagiu(&F, 1., 0., 1e-12, 2000, ws.get(), &tail, &err);
  gsl_set_error_handler(old);
  if ((s1 && s1 != GSL_EROUND) || (s2 && s2 != GSL_EROUND && s2 != GSL_EMAXITER))
    throw std::runtime_error("correlation_length: quadrature failed for model " + describe());
  return scale_length * (head + tail);
}

std::string CorrelationModel::describe() const {
  std::string s = to_string(family) + "(scale_length=" + format_double(scale_length);
  if (family == CorrelationFamily::stable || family == CorrelationFamily::generalized_cauchy)
    s += ", alpha=" + format_double(alpha);
  if (family == CorrelationFamily::generalized_cauchy) s += ", beta=" + format_double(beta);
  if (family == CorrelationFamily::matern) s += ", nu=" + format_double(nu);
  return s + ")";
}

CorrelationModel CorrelationModel::stable_from_A(double A, double alpha) {
  require_in_range("correlation/A", A, 0., std::numeric_limits<double>::infinity(), true, true);
  require_in_range("correlation/alpha", alpha, 0., 2., true, false);
  CorrelationModel m;
  m.family = CorrelationFamily::stable;
  m.alpha = alpha;
  m.scale_length = std::pow(A, -1. / alpha); // exp(-A r^alpha) = exp(-(r/l)^alpha)
  m.validate();
  return m;
}

CorrelationModel CorrelationModel::with_scale_length(CorrelationModel shape, double l) {
  shape.scale_length = l;
  shape.validate();
  return shape;
}

CorrelationModel CorrelationModel::with_correlation_length(CorrelationModel shape, double l_c) {
  require_in_range("correlation/correlation_length", l_c, 0.,
                   std::numeric_limits<double>::infinity(), true, true);
  shape.scale_length = 1.;
  const double unit_lc = shape.correlation_length(); // l_c is linear in the scale length
  shape.scale_length = l_c / unit_lc;
  shape.validate();
  return shape;
}

} // namespace periscale::randomfields

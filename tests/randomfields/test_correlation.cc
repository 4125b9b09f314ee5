// Correlation models: l_c by quadrature against closed forms (independent reference: the
// analytic integrals of eq. (4)), parameterizations, and invalid inputs.
#include "periscale/core/errors.h"
#include "periscale/randomfields/correlation.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace periscale;
using namespace periscale::randomfields;

TEST(Correlation, StableLcQuadratureMatchesClosedFormGamma) {
  for (double alpha : {0.3, 0.5, 1.0, 1.5, 2.0}) {
    CorrelationModel m = CorrelationModel::stable_from_A(2.5, alpha);
    const double closed = std::tgamma(1. + 1. / alpha) / std::pow(2.5, 1. / alpha); // eq. (4)
    EXPECT_NEAR(m.correlation_length(), closed, 1e-9 * closed) << "alpha " << alpha;
    EXPECT_NEAR(m.correlation_length_closed_form(), closed, 1e-12 * closed);
  }
}

TEST(Correlation, MaternAndCauchyLcMatchClosedForms) {
  for (double nu : {0.5, 1.5, 2.5, 7.0}) {
    CorrelationModel m;
    m.family = CorrelationFamily::matern;
    m.nu = nu;
    m.scale_length = 0.3;
    EXPECT_NEAR(m.correlation_length(), m.correlation_length_closed_form(), 1e-7) << nu;
  }
  // Matern nu = 1/2 is the exponential model: rho = exp(-r/l).
  CorrelationModel m;
  m.family = CorrelationFamily::matern;
  m.nu = 0.5;
  m.scale_length = 0.3;
  for (double r : {0.01, 0.2, 1.0}) EXPECT_NEAR(m(r), std::exp(-r / 0.3), 1e-10);
  CorrelationModel c;
  c.family = CorrelationFamily::generalized_cauchy;
  c.alpha = 2;
  c.beta = 2;
  c.scale_length = 0.7;
  EXPECT_NEAR(c.correlation_length(), 0.7 * M_PI / 2, 1e-8);
}

TEST(Correlation, GivenLcReproducesLcAndA) {
  CorrelationModel shape;
  shape.alpha = 1.3;
  const auto m = CorrelationModel::with_correlation_length(shape, 0.02);
  EXPECT_NEAR(m.correlation_length(), 0.02, 1e-12);
  const auto back = CorrelationModel::stable_from_A(m.stable_A(), 1.3);
  EXPECT_NEAR(back.scale_length, m.scale_length, 1e-14);
  EXPECT_DOUBLE_EQ(m(0.), 1.);
  EXPECT_NEAR(m(0.01), std::exp(-m.stable_A() * std::pow(0.01, 1.3)), 1e-14); // eq. (3)
}

TEST(Correlation, InvalidInputsNameTheParameter) {
  auto expect_param = [](auto f, const std::string& name) {
    try {
      f();
      FAIL() << "no exception for " << name;
    } catch (const InvalidParameter& e) {
      EXPECT_EQ(e.parameter(), name);
      EXPECT_NE(std::string(e.what()).find("allowed"), std::string::npos);
    }
  };
  expect_param([] { CorrelationModel::stable_from_A(1., 0.); }, "correlation/alpha");
  expect_param([] { CorrelationModel::stable_from_A(1., 2.1); }, "correlation/alpha");
  expect_param([] { CorrelationModel::stable_from_A(1., -1.); }, "correlation/alpha");
  expect_param([] { CorrelationModel::stable_from_A(0., 1.); }, "correlation/A");
  expect_param([] { CorrelationModel::stable_from_A(-2., 1.); }, "correlation/A");
  expect_param([] { CorrelationModel::with_correlation_length({}, -1.); },
               "correlation/correlation_length");
  CorrelationModel c;
  c.family = CorrelationFamily::generalized_cauchy;
  c.beta = 0.8; // l_c diverges
  expect_param([&] { c.correlation_length(); }, "correlation/beta");
}

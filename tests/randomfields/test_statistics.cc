// Statistics utilities against exact references: l_c of a sampled analytic covariance, radial
// and axis covariance agreement on the same field, Student-t intervals.
#include "periscale/randomfields/circulant_embedding.h"
#include "periscale/randomfields/statistics.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace periscale::randomfields;

TEST(Statistics, LcEstimateOfSampledModelMatchesQuadrature) {
  CorrelationModel s;
  s.alpha = 1.;
  const auto m = CorrelationModel::with_correlation_length(s, 0.02);
  std::vector<double> c;
  for (int k = 0; k <= 400; ++k) c.push_back(3.0 * m(k * 0.0005)); // variance 3, dx 0.5 mm
  // trapezoid error for exp(-x/l): dx^2/(12 l) ~ 1e-6 m
  EXPECT_NEAR(estimate_correlation_length(c, 0.0005), 0.02, 2e-6);
}

TEST(Statistics, RadialAndAxisCovarianceAgreeAtAxisLags) {
  CorrelationModel s;
  s.alpha = 1.5;
  GaussianFieldGenerator g(CorrelationModel::with_correlation_length(s, 5.),
                           Lattice::make(2, {120, 120, 1}, {1, 1, 1}));
  const auto f = g.realization(2, 0);
  const auto rc = radial_covariance(f, g.lattice(), 10., 0.5);
  const auto c0 = axis_covariance(f, g.lattice(), 0, 10);
  const auto c1 = axis_covariance(f, g.lattice(), 1, 10);
  // r = 0 bin: both are the (biased) sample variance; exact identity.
  EXPECT_NEAR(rc.covariance[0], c0[0], 1e-10);
  EXPECT_NEAR(rc.pairs[0], 120. * 120., 1e-9);
  // Bins of 0.5: the r = 1 bin (index 2) holds exactly the 4 axis neighbours, so it is the mean
  // of the two axis estimates (equal pair counts on a square lattice).
  EXPECT_NEAR(rc.covariance[2], 0.5 * (c0[1] + c1[1]), 1e-10);
  EXPECT_NEAR(rc.pairs[2], 4. * 120. * 119., 1e-9);
}

TEST(Statistics, SummaryUsesStudentT) {
  std::vector<double> x{1., 2., 3., 4.};
  const auto s = summarize(x);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_NEAR(s.sd, std::sqrt(5. / 3.), 1e-14);
  EXPECT_NEAR(s.ci95, 3.182446305 * s.sd / 2., 1e-8); // t_{0.975, 3}
}

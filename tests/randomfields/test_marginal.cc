// Marginal transforms against their target distributions (KS tests and means within standard
// errors; the target CDFs and moments are the independent reference). Fixed seeds.
#include "periscale/core/errors.h"
#include "periscale/randomfields/circulant_embedding.h"
#include "periscale/randomfields/marginal.h"
#include "periscale/randomfields/statistics.h"

#include "../expect_parameter.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace periscale;
using namespace periscale::randomfields;

namespace {
std::vector<double> iid_normals(std::size_t n, std::uint64_t seed) {
  return white_noise(Lattice::make(1, {n, 1, 1}, {1, 1, 1}), seed, 0);
}
} // namespace

TEST(Marginal, WeibullWithMeanHasMeanAndShapeKs) {
  for (double m : {0.5, 50.0}) {
    const Marginal w = Marginal::weibull_with_mean(m, 55e9); // K of granite, Pa
    EXPECT_NEAR(w.distribution_mean(), 55e9, 1e-6 * 55e9);
    auto x = iid_normals(50000, 17 + static_cast<int>(m));
    w.apply(x);
    const auto s = summarize(x);
    EXPECT_NEAR(s.mean, 55e9, 4 * s.stderr) << "m = " << m;
    const auto ks = ks_test(x, [&](double v) { return w.cdf(v); });
    EXPECT_GT(ks.p_value, 1e-3) << "m = " << m << " D = " << ks.statistic;
    // A wrong shape is rejected by the same test (power check).
    const Marginal wrong = Marginal::weibull_with_mean(m * 1.1, 55e9);
    EXPECT_LT(ks_test(x, [&](double v) { return wrong.cdf(v); }).p_value, 1e-3);
  }
}

TEST(Marginal, LognormalUniformGaussianMoments) {
  auto z = iid_normals(100000, 3);
  auto x = z;
  const Marginal ln = Marginal::lognormal(2627., 262.7);
  ln.apply(x);
  auto s = summarize(x);
  EXPECT_NEAR(s.mean, 2627., 4 * s.stderr);
  EXPECT_NEAR(s.sd, 262.7, 4 * 262.7 / std::sqrt(2. * x.size()) * 1.5);
  EXPECT_GT(ks_test(x, [&](double v) { return ln.cdf(v); }).p_value, 1e-3);
  x = z;
  const Marginal u = Marginal::uniform(-1., 3.);
  u.apply(x);
  EXPECT_GT(ks_test(x, [&](double v) { return u.cdf(v); }).p_value, 1e-3);
  x = z;
  Marginal::gaussian(2627., 262.7).apply(x);
  s = summarize(x);
  EXPECT_NEAR(s.mean, 2627., 4 * s.stderr);
}

TEST(Marginal, FluctuationScalingKeepsMeanDividesSd) {
  auto x = iid_normals(20000, 5);
  Marginal::gaussian(2627., 262.7).apply(x);
  const auto before = sample_moments(x);
  scale_fluctuation(x, 2627., 1000.);
  const auto after = sample_moments(x);
  EXPECT_NEAR(after.mean - 2627., (before.mean - 2627.) / 1000., 1e-9);
  EXPECT_NEAR(std::sqrt(after.variance), std::sqrt(before.variance) / 1000., 1e-9);
}

TEST(Marginal, InvalidInputsNameTheParameter) {
  auto name_of = [](auto f) { return invalid_parameter_name(f); };
  EXPECT_EQ(name_of([] { Marginal::gaussian(0., -1.); }), "marginal/sd");
  EXPECT_EQ(name_of([] { Marginal::weibull(0., 1.); }), "marginal/weibull_shape");
  EXPECT_EQ(name_of([] { Marginal::weibull(2., -1.); }), "marginal/weibull_scale");
  EXPECT_EQ(name_of([] { Marginal::lognormal(-5., 1.); }), "marginal/mean");
  EXPECT_EQ(name_of([] { Marginal::uniform(2., 1.); }), "marginal/upper");
  std::vector<double> v{1., 2.};
  EXPECT_EQ(name_of([&] { scale_fluctuation(v, 0., 0.); }), "marginal/fluctuation_divisor");
}

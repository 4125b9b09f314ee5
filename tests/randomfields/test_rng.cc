// Portable normal generator: distribution (Kolmogorov-Smirnov against Phi), moments within
// standard errors, and stream independence. Fixed seeds.
#include "periscale/randomfields/rng.h"
#include "periscale/randomfields/statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace periscale::randomfields;

TEST(Rng, ZigguratNormalPassesKsAgainstPhi) {
  Xoshiro256pp g(stream_key(42, 0));
  std::vector<double> x(200000);
  fill_standard_normal(g, x.data(), x.size());
  const auto ks = ks_test(x, normal_cdf);
  EXPECT_GT(ks.p_value, 1e-3) << "D = " << ks.statistic;
  // The tail beyond the ziggurat's base (|z| > 3.44) has probability 5.8e-4: check its count
  // within 4 standard errors of the binomial.
  double tail = 0;
  for (double v : x) tail += std::abs(v) > 3.442619855899;
  const double p = 2 * normal_upper_tail(3.442619855899), n = x.size();
  EXPECT_NEAR(tail, n * p, 4 * std::sqrt(n * p * (1 - p)));
}

TEST(Rng, MomentsWithinFourStandardErrors) {
  Xoshiro256pp g(stream_key(7, 3));
  const std::size_t n = 400000;
  std::vector<double> x(n);
  fill_standard_normal(g, x.data(), n);
  const auto m = sample_moments(x);
  EXPECT_NEAR(m.mean, 0., 4. / std::sqrt(n));
  EXPECT_NEAR(m.variance, 1., 4. * std::sqrt(2. / (n - 1)));
  double m4 = 0;
  for (double v : x) m4 += v * v * v * v;
  EXPECT_NEAR(m4 / n, 3., 4. * std::sqrt(96. / n)); // Var(z^4) = 105 - 9 = 96
}

TEST(Rng, StreamsAreDistinctAndReproducible) {
  EXPECT_NE(stream_key(1, 0, 0), stream_key(1, 0, 1));
  EXPECT_NE(stream_key(1, 0, 0), stream_key(1, 1, 0));
  EXPECT_NE(stream_key(1, 2), stream_key(2, 1));
  Xoshiro256pp a(stream_key(5, 9)), b(stream_key(5, 9)), c(stream_key(5, 10));
  int same = 0;
  for (int i = 0; i < 1000; ++i) {
    const auto va = a(), vb = b(), vc = c();
    EXPECT_EQ(va, vb);
    same += (va == vc);
  }
  EXPECT_EQ(same, 0);
  // Correlation between neighbouring streams' normals: |r| < 4 / sqrt(n).
  Xoshiro256pp s1(stream_key(11, 0, 0)), s2(stream_key(11, 0, 1));
  const int n = 100000;
  double r = 0;
  const auto& N = StandardNormal::instance();
  for (int i = 0; i < n; ++i) r += N(s1) * N(s2);
  EXPECT_LT(std::abs(r / n), 4. / std::sqrt(n));
}

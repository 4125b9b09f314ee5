// Circulant embedding: exactness in distribution (ensemble covariance against the model within
// standard errors — the model is the independent reference), reproducibility, clipping and tau
// (against a brute-force DFT of the embedding), hard cases, and invalid inputs.
#include "periscale/core/errors.h"
#include "periscale/randomfields/circulant_embedding.h"
#include "periscale/randomfields/statistics.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>

using namespace periscale;
using namespace periscale::randomfields;

namespace {
CorrelationModel stable(double alpha, double lc) {
  CorrelationModel s;
  s.alpha = alpha;
  return CorrelationModel::with_correlation_length(s, lc);
}

// Per realization, the spatial mean of z(x) z(x + lag) over all x with x + lag inside; the
// realizations are independent, so the ensemble mean has a proper standard error.
void expect_covariance(const GaussianFieldGenerator& gen, std::size_t n_real,
                       const std::vector<std::array<int, 3>>& lags, double n_se) {
  const Lattice& L = gen.lattice();
  std::vector<std::vector<double>> products(lags.size());
  std::vector<double> point_mean, point_var_terms;
  auto fields = gen.realizations(99, 0, n_real);
  for (const auto& f : fields) {
    for (std::size_t q = 0; q < lags.size(); ++q) {
      const auto& d = lags[q];
      double s = 0;
      std::size_t cnt = 0;
      for (std::size_t i = 0; i + d[0] < L.n[0]; ++i)
        for (std::size_t j = 0; j + d[1] < L.n[1]; ++j)
          for (std::size_t k = 0; k + d[2] < L.n[2]; ++k) {
            s += f[(i * L.n[1] + j) * L.n[2] + k] *
                 f[((i + d[0]) * L.n[1] + j + d[1]) * L.n[2] + k + d[2]];
            ++cnt;
          }
      products[q].push_back(s / cnt);
    }
    point_mean.push_back(f[L.size() / 2]);
  }
  for (std::size_t q = 0; q < lags.size(); ++q) {
    const auto& d = lags[q];
    const double r = std::sqrt(double(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])) * L.spacing[0];
    const auto s = summarize(products[q]);
    EXPECT_NEAR(s.mean, gen.model()(r), n_se * s.stderr)
        << "lag (" << d[0] << "," << d[1] << "," << d[2] << ") r=" << r;
  }
  const auto pm = summarize(point_mean);
  EXPECT_NEAR(pm.mean, 0., n_se / std::sqrt(double(n_real)));
  EXPECT_NEAR(pm.sd * pm.sd, 1., n_se * std::sqrt(2. / (n_real - 1)));
}
} // namespace

TEST(Embedding, EnsembleCovarianceMatchesModel2D_4se) {
  for (double alpha : {0.7, 1.0, 2.0}) {
    GaussianFieldGenerator gen(stable(alpha, 4.), Lattice::make(2, {48, 40, 1}, {1, 1, 1}));
    ASSERT_TRUE(gen.info().exact) << gen.info().describe();
    expect_covariance(gen, 400,
                      {{0, 0, 0}, {1, 0, 0}, {0, 3, 0}, {3, 4, 0}, {9, 0, 0}, {12, 12, 0}}, 4.);
  }
}

TEST(Embedding, EnsembleCovarianceMatchesModel1Dand3D_4se) {
  GaussianFieldGenerator g1(stable(1.5, 3.), Lattice::make(1, {200, 1, 1}, {1, 1, 1}));
  expect_covariance(g1, 400, {{0, 0, 0}, {1, 0, 0}, {5, 0, 0}, {15, 0, 0}}, 4.);
  GaussianFieldGenerator g3(stable(1.0, 2.), Lattice::make(3, {14, 12, 10}, {0.5, 0.5, 0.5}));
  expect_covariance(g3, 300, {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {0, 0, 3}, {2, 2, 1}}, 4.);
  // Matern (a model without a spectrum in closed form here): same check.
  CorrelationModel m;
  m.family = CorrelationFamily::matern;
  m.nu = 1.5;
  m.scale_length = 3.;
  GaussianFieldGenerator gm(m, Lattice::make(2, {40, 40, 1}, {1, 1, 1}));
  expect_covariance(gm, 300, {{0, 0, 0}, {2, 0, 0}, {3, 4, 0}}, 4.);
}

TEST(Embedding, SameSeedSameFieldsAnyThreadCountAndAlone) {
  GaussianFieldGenerator gen(stable(1., 20.), Lattice::make(2, {300, 257, 1}, {1, 1, 1}));
  omp_set_num_threads(1);
  auto a = gen.realizations(123, 0, 4);
  omp_set_num_threads(2);
  auto b = gen.realizations(123, 0, 4);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(a[k], b[k]) << "realization " << k;
  EXPECT_EQ(gen.realization(123, 3), a[3]); // realization k on its own
  auto c = gen.realizations(123, 1, 2);     // offset batch
  EXPECT_EQ(c[0], a[1]);
  EXPECT_EQ(c[1], a[2]);
  EXPECT_NE(gen.realization(124, 0), a[0]);
  GaussianFieldGenerator g3(stable(1., 3.), Lattice::make(3, {20, 21, 22}, {1, 1, 1}));
  omp_set_num_threads(1);
  auto x = g3.realization(5, 1);
  omp_set_num_threads(2);
  EXPECT_EQ(g3.realization(5, 1), x);
}

TEST(Embedding, ClippingReportsTauEqualToBruteForceDft) {
  // Gaussian covariance with l_c comparable to the domain: the minimal embedding is not
  // nonnegative definite.
  const auto model = stable(2., 25.);
  const Lattice L = Lattice::make(1, {40, 1, 1}, {1, 1, 1});
  EmbeddingOptions opt;
  opt.max_padding_factor = 1.0; // no growth allowed
  EXPECT_THROW(
      {
        try {
          GaussianFieldGenerator g(model, L, opt);
        } catch (const std::runtime_error& e) {
          EXPECT_NE(std::string(e.what()).find("embedding/max_bytes"), std::string::npos);
          throw;
        }
      },
      std::runtime_error);
  opt.allow_approximation = true;
  GaussianFieldGenerator g(model, L, opt);
  ASSERT_FALSE(g.info().exact);
  const std::size_t m = g.info().m[0];
  double neg = 0, sum = 0;
  for (std::size_t k = 0; k < m; ++k) {
    double lam = 0;
    for (std::size_t j = 0; j < m; ++j)
      lam += model(double(std::min(j, m - j))) * std::cos(2 * M_PI * double(j * k) / m);
    sum += lam;
    if (lam < 0) neg -= lam;
  }
  EXPECT_GT(neg / sum, 1e-8);
  EXPECT_NEAR(g.info().tau, neg / sum, 1e-9 * std::max(1., neg / sum));
  EXPECT_NEAR(sum, double(m), 1e-8 * m); // trace = M rho(0)
  const auto f = g.realization(1, 0);
  for (double v : f) EXPECT_TRUE(std::isfinite(v));
  // Allowed growth makes it exact.
  EmbeddingOptions grow;
  grow.max_padding_factor = 8.;
  GaussianFieldGenerator ge(model, L, grow);
  EXPECT_TRUE(ge.info().exact);
  EXPECT_GT(ge.info().growth_steps, 0);
}

TEST(Embedding, RoundOffNegativeEigenvaluesDoNotCountAlpha2At1000Squared) {
  // Gaussian covariance: the spectrum underflows, eigenvalues of -1e-16 * max appear.
  GaussianFieldGenerator g(stable(2., 20.), Lattice::make(2, {1000, 1000, 1}, {1, 1, 1}));
  EXPECT_TRUE(g.info().exact) << g.info().describe();
  EXPECT_EQ(g.info().growth_steps, 0);
  EXPECT_LT(g.info().min_eigenvalue_relative, 0.); // there is round-off, and it is tolerated
  const auto f = g.realization(3, 0);
  const auto m = sample_moments(f);
  EXPECT_NEAR(m.variance, 1., 0.2); // one realization, l_c = 20 cells: loose
}

TEST(Embedding, Hard3DCases128Cubed) {
  {
    GaussianFieldGenerator g(stable(2., 20.), Lattice::make(3, {128, 128, 128}, {1, 1, 1}));
    EXPECT_TRUE(g.info().exact) << g.info().describe();
    auto f = g.realization(1, 0);
    for (double v : {f.front(), f[f.size() / 2], f.back()}) EXPECT_TRUE(std::isfinite(v));
  }
  {
    EmbeddingOptions opt;
    opt.max_bytes = 1.5e9;
    GaussianFieldGenerator g(stable(1., 20.), Lattice::make(3, {128, 128, 128}, {1, 1, 1}), opt);
    EXPECT_TRUE(g.info().exact) << g.info().describe();
    EXPECT_LE(g.info().bytes, 1.5e9);
  }
}

TEST(Embedding, InvalidInputs) {
  try {
    EmbeddingOptions opt;
    opt.max_bytes = 1e4;
    GaussianFieldGenerator g(stable(1., 5.), Lattice::make(2, {100, 100, 1}, {1, 1, 1}), opt);
    FAIL();
  } catch (const InvalidParameter& e) {
    EXPECT_EQ(e.parameter(), "embedding/max_bytes");
  }
  try {
    Lattice::make(2, {0, 10, 1}, {1, 1, 1});
    FAIL();
  } catch (const InvalidParameter& e) {
    EXPECT_EQ(e.parameter(), "lattice/nx");
  }
  try {
    Lattice::make(2, {10, 10, 1}, {1, -1, 1});
    FAIL();
  } catch (const InvalidParameter& e) {
    EXPECT_EQ(e.parameter(), "lattice/spacing");
  }
  CorrelationModel bad;
  bad.alpha = 2.5;
  EXPECT_THROW(GaussianFieldGenerator(bad, Lattice::make(1, {10, 1, 1}, {1, 1, 1})),
               InvalidParameter);
}

TEST(Embedding, WhiteNoiseIsUncorrelatedAndReproducible) {
  const Lattice L = Lattice::make(2, {200, 200, 1}, {1, 1, 1});
  auto w = white_noise(L, 8, 0);
  EXPECT_EQ(w, white_noise(L, 8, 0));
  EXPECT_NE(w, white_noise(L, 8, 1));
  const auto c = axis_covariance(w, L, 0, 3);
  const double se = 1. / std::sqrt(double(L.size()));
  EXPECT_NEAR(c[0], 1., 4 * std::sqrt(2.) * se);
  for (int k = 1; k <= 3; ++k) EXPECT_NEAR(c[k], 0., 4 * se);
}

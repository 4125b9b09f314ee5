// Heterogeneity cases of the stochastic studies (paper Sec. 6, Fig. 11): the drawn property
// fields have the requested one-point statistics and correlation (checked against the model
// with standard errors of the ensemble), joints break exactly the bonds their geometry says,
// naive averaging replaces fields by their means, realizations are reproducible.
#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/peridynamics/heterogeneity.h"
#include "periscale/peridynamics/impact_run.h"
#include "periscale/randomfields/statistics.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <numeric>

using namespace periscale;
using namespace periscale::peridynamics;

namespace {

System column(std::array<std::size_t, 3> n, double h) {
  SolverOptions o;
  o.spacing = h;
  o.contact.enabled = false;
  BodySpec b{"column",
             Material::westerly_granite(),
             {0., 0., 0.},
             {n[0] * h, n[1] * h, n[2] * h},
             {0., 0., 0.}};
  return System({b}, o);
}

double mean_of(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.) / double(v.size());
}

} // namespace

// Weibull with scale K0 = mean / Gamma(1 + 1/m): the sample mean of 16000 independent values
// lies within 4 standard errors (SD of the Weibull law / sqrt(n)) of the homogeneous value.
TEST(Heterogeneity, WeibullFieldsHaveTheRequestedMeanWithin4StandardErrors) {
  System s = column({40, 20, 20}, 1e-3);
  const Material g = Material::westerly_granite();
  for (double m : {0.5, 50.}) {
    for (auto [prop, mean] : {std::pair{NodeProperty::bulk_modulus, g.bulk_modulus},
                              std::pair{NodeProperty::critical_stretch, g.critical_stretch}}) {
      Heterogeneity h;
      PropertyFieldSpec f;
      f.property = prop;
      f.marginal = randomfields::Marginal::weibull_with_mean(m, mean);
      h.fields.push_back(f);
      HeterogeneitySampler smp(h, s.bodies()[0], 1e-3);
      const auto v = smp.field_values(0, 7, 3);
      ASSERT_EQ(v.size(), 16000u);
      const double se = f.marginal.distribution_sd() / std::sqrt(double(v.size()));
      EXPECT_NEAR(mean_of(v), mean, 4. * se) << to_string(prop) << " m = " << m;
      EXPECT_EQ(v, smp.field_values(0, 7, 3)); // realization (seed, r) is reproducible
      EXPECT_NE(v, smp.field_values(0, 7, 4)); // and differs between realizations
    }
  }
}

// Correlated Gaussian density (powered exponential, alpha = 1, l_c = 4 mm on a 1 mm lattice):
// over 40 realizations, the mean, the variance and the covariance at lags 1, 2, 4, 8 along x
// (about the known mean) agree with the model within 4 standard errors of the ensemble, and
// the correlation length estimated from the ensemble covariance (eq. (4)) is within 10 %.
TEST(Heterogeneity, CorrelatedDensityFieldHasRequestedMeanSdAndCorrelation) {
  System s = column({40, 20, 20}, 1e-3);
  Heterogeneity h;
  PropertyFieldSpec f;
  f.property = NodeProperty::density;
  f.marginal = randomfields::Marginal::gaussian(2627., 262.7);
  f.correlated = true;
  f.correlation = randomfields::CorrelationModel::with_correlation_length(
      randomfields::CorrelationModel{randomfields::CorrelationFamily::stable, 1., 1.}, 4e-3);
  h.fields.push_back(f);
  HeterogeneitySampler smp(h, s.bodies()[0], 1e-3);
  const std::size_t R = 40, L = 20;
  std::vector<double> means;
  std::vector<std::vector<double>> cov(L);
  for (std::size_t r = 0; r < R; ++r) {
    const auto v = smp.field_values(0, 11, r);
    means.push_back(mean_of(v));
    for (std::size_t k = 0; k < L; ++k) {
      double acc = 0.;
      std::size_t n = 0;
      for (std::size_t ix = 0; ix + k < 40; ++ix)
        for (std::size_t yz = 0; yz < 400; ++yz) {
          acc += (v[ix * 400 + yz] - 2627.) * (v[(ix + k) * 400 + yz] - 2627.);
          ++n;
        }
      cov[k].push_back(acc / double(n));
    }
  }
  const auto m = randomfields::summarize(means);
  EXPECT_NEAR(m.mean, 2627., 4. * m.stderr);
  std::vector<double> mean_cov;
  for (std::size_t k = 0; k < L; ++k) {
    const auto c = randomfields::summarize(cov[k]);
    mean_cov.push_back(c.mean);
    const double model = 262.7 * 262.7 * f.correlation(double(k) * 1e-3);
    if (k == 0 || k == 1 || k == 2 || k == 4 || k == 8) {
      EXPECT_NEAR(c.mean, model, 4. * c.stderr) << "lag " << k;
    }
  }
  EXPECT_NEAR(std::sqrt(mean_cov[0]), 262.7, 0.05 * 262.7);
  const double lc = randomfields::estimate_correlation_length(mean_cov, 1e-3);
  EXPECT_NEAR(lc, 4e-3, 0.1 * 4e-3);
  // RV/1000: same mean, fluctuation divided by 1000
  h.fields[0].fluctuation_divisor = 1000.;
  HeterogeneitySampler small(h, s.bodies()[0], 1e-3);
  const auto a = smp.field_values(0, 11, 0), b = small.field_values(0, 11, 0);
  for (std::size_t i = 0; i < a.size(); i += 997)
    EXPECT_NEAR(b[i] - 2627., (a[i] - 2627.) / 1000., 1e-9);
}

// Zero-thickness joint: a bond is broken exactly when its ends lie on opposite sides of the
// plane (checked bond by bond from the geometry); 1.53 mm joint on a 0.5 mm lattice (horizon
// 1.5 mm < 1.53 mm): nodes inside the slab are 100 % damaged, nodes farther than a horizon from
// it are undamaged.
TEST(Heterogeneity, JointsBreakExactlyTheBondsTheirGeometrySays) {
  for (double t : {0., 1.53e-3}) {
    const double h = 0.5e-3;
    System s = column({24, 16, 4}, h);
    Heterogeneity het;
    het.joint.enabled = true;
    het.joint.thickness = t;
    het.joint.angle_deg = 40.; // 45 deg puts lattice nodes exactly on the plane (ties)
    HeterogeneitySampler smp(het, s.bodies()[0], h);
    const auto applied = smp.apply(s, 0, 1, 0);
    EXPECT_GT(applied.joint_half_bonds_broken, 0u);
    const auto& b = s.bodies()[0];
    const std::array<double, 3> p{b.origin[0] - 0.5 * h + 12 * h, b.origin[1] - 0.5 * h + 8 * h,
                                  b.origin[2] - 0.5 * h + 2 * h};
    const double c = std::cos(40. * M_PI / 180.), sn = std::sin(40. * M_PI / 180.);
    auto dist = [&](std::size_t i) { return (s.rx[i] - p[0]) * c + (s.ry[i] - p[1]) * sn; };
    // the joint is recorded and applied when finalize allocates the bond states
    EXPECT_TRUE(s.bond_state.empty());
    s.finalize();
    std::size_t broken = 0;
    for (std::size_t i = 0; i < s.size(); ++i)
      for (std::size_t k = 0; k < s.stencil_size(); ++k) {
        const auto st = s.bond_state[s.bond_slot(i, k)];
        if (st == 2) continue;
        const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
        const double si = dist(i), sj = dist(j);
        const bool expect = t == 0.
                                ? (si < 0) != (sj < 0)
                                : !((si >= t / 2 && sj >= t / 2) || (si <= -t / 2 && sj <= -t / 2));
        // 0 mm: a closed crack (bond_cut = 3, the default); thicker joints: broken (1)
        const std::uint8_t mark = t == 0. ? 3 : 1;
        EXPECT_EQ(st == mark, expect) << "bond " << i << "-" << j;
        EXPECT_TRUE(st == 0 || st == mark) << "bond " << i << "-" << j;
        broken += st == mark;
      }
    EXPECT_EQ(broken, applied.joint_half_bonds_broken);
    const auto d = s.damage();
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (t > 0 && std::abs(dist(i)) < t / 2) {
        EXPECT_EQ(d[i], 1.) << "node " << i;
      }
      if (std::abs(dist(i)) > t / 2 + s.horizon()) {
        EXPECT_EQ(d[i], 0.) << "node " << i;
      }
      if (t == 0. && std::abs(dist(i)) < 0.5 * h) {
        EXPECT_LT(d[i], 1.); // still bonded to its own side
      }
    }
  }
}

// Strategy 2: every random property replaced by its population mean (Weibull mean = the
// homogeneous value up to round-off), perturbation dropped, the deterministic joint kept.
TEST(Heterogeneity, NaiveAverageUsesMeansAndKeepsTheJoint) {
  Heterogeneity h;
  h.node_perturbation = 0.2;
  PropertyFieldSpec f;
  f.property = NodeProperty::bulk_modulus;
  f.marginal = randomfields::Marginal::weibull_with_mean(0.5, 3.694e10);
  h.fields.push_back(f);
  h.joint.enabled = true;
  const auto n = h.naive_average();
  EXPECT_TRUE(h.random());
  EXPECT_FALSE(n.random() && n.node_perturbation > 0);
  EXPECT_EQ(n.node_perturbation, 0.);
  ASSERT_EQ(n.fields.size(), 1u);
  EXPECT_NEAR(n.fields[0].mean(), 3.694e10, 1e-9 * 3.694e10);
  EXPECT_EQ(n.fields[0].marginal.distribution_sd(), 0.);
  EXPECT_TRUE(n.joint.enabled);
  System s = column({8, 6, 6}, 1e-3);
  HeterogeneitySampler smp(n, s.bodies()[0], 1e-3);
  smp.apply(s, 0, 5, 0);
  for (double K : s.bulk_modulus) EXPECT_NEAR(K, 3.694e10, 1e-9 * 3.694e10);
}

// Node perturbation moves only the chosen body, by at most a * h per axis, reproducibly.
TEST(Heterogeneity, NodePerturbationBoundedAndReproducible) {
  System a = column({10, 6, 6}, 1e-3), b = column({10, 6, 6}, 1e-3);
  const auto x0 = a.rx;
  Heterogeneity h;
  h.node_perturbation = 0.2;
  HeterogeneitySampler smp(h, a.bodies()[0], 1e-3);
  smp.apply(a, 0, 3, 2);
  smp.apply(b, 0, 3, 2);
  EXPECT_EQ(a.rx, b.rx);
  double mx = 0.;
  for (std::size_t i = 0; i < x0.size(); ++i) mx = std::max(mx, std::abs(a.rx[i] - x0[i]));
  EXPECT_LE(mx, 0.2e-3 + 1e-15);
  EXPECT_GT(mx, 0.1e-3);
}

TEST(Heterogeneity, RejectsInvalidFieldsNamingTheParameter) {
  System s = column({8, 6, 6}, 1e-3);
  Heterogeneity h;
  PropertyFieldSpec f;
  f.property = NodeProperty::density;
  f.marginal = randomfields::Marginal::gaussian(2627., 1000.); // reaches zero within 5 SD
  h.fields.push_back(f);
  try {
    HeterogeneitySampler smp(h, s.bodies()[0], 1e-3);
    FAIL() << "accepted a Gaussian density that reaches zero";
  } catch (const InvalidParameter& e) {
    EXPECT_NE(std::string(e.what()).find("field_0/marginal/sd"), std::string::npos) << e.what();
  }
  h.fields.clear();
  h.node_perturbation = 0.7;
  EXPECT_THROW(HeterogeneitySampler(h, s.bodies()[0], 1e-3), InvalidParameter);
}

// A property file must have the body lattice's shape: the same 288 values as (6, 6, 8) (a
// transposed array) or flat would be scrambled onto the nodes; NaN or a negative modulus is a
// wrong file. The error names the parameter and the expected shape.
TEST(Heterogeneity, PropertyFileMustHaveTheLatticeShapeAndPositiveValues) {
  System s = column({8, 6, 6}, 1e-3);
  const std::string dir = ::testing::TempDir() + "periscale_" + std::to_string(::getpid()) + "_";
  auto write = [&](const std::string& name, std::vector<std::uint64_t> shape, double bad) {
    std::vector<double> v(288, 2627.);
    v[17] = bad;
    auto f = h5::File::create(dir + name);
    f.write("/field", shape, v.data(), {"Pa", "test property field"});
    f.commit();
    return dir + name;
  };
  auto sampler_error = [&](const std::string& file) -> std::string {
    Heterogeneity h;
    PropertyFieldSpec f;
    f.property = NodeProperty::density;
    f.hdf5_file = file;
    f.hdf5_dataset = "/field";
    h.fields.push_back(f);
    try {
      HeterogeneitySampler smp(h, s.bodies()[0], 1e-3);
      EXPECT_EQ(mean_of(smp.field_values(0, 1, 0)), (287. * 2627. + 2627.) / 288.);
      return "";
    } catch (const InvalidParameter& e) {
      return e.what();
    }
  };
  EXPECT_EQ(sampler_error(write("good.h5", {8, 6, 6}, 2627.)), "");
  EXPECT_EQ(sampler_error(write("good4.h5", {1, 8, 6, 6}, 2627.)), "");
  const std::string transposed = sampler_error(write("transposed.h5", {6, 6, 8}, 2627.));
  EXPECT_NE(transposed.find("field_0/hdf5_dataset"), std::string::npos) << transposed;
  EXPECT_NE(transposed.find("(8, 6, 6)"), std::string::npos) << transposed;
  EXPECT_NE(sampler_error(write("flat.h5", {288}, 2627.)).find("shape (288)"), std::string::npos);
  EXPECT_NE(sampler_error(write("nan.h5", {8, 6, 6}, NAN)).find("flat index 17"),
            std::string::npos);
  EXPECT_NE(sampler_error(write("negative.h5", {8, 6, 6}, -1.)).find("finite and in"),
            std::string::npos);
}

// Hardening issue item 4: a file's values meet the property's range at every node (named by its
// lattice index) and a solid's range in the mean, as the scalar material parameters do; the
// values of the reproduction (density 3.7e10 kg/m^3, K = 37 Pa everywhere, a denormal
// 5e-324 Pa, 1e300 Pa) were accepted with exit 0 before. A heavy-tail node (1 Pa, as the
// paper's Weibull m = 0.5 field draws at 0.5 mm) in a granite field stays accepted.
TEST(Heterogeneity, FieldValuesOutsideThePropertyRangeAreRefused) {
  System s = column({8, 6, 6}, 1e-3);
  const std::string dir =
      ::testing::TempDir() + "periscale_range_" + std::to_string(::getpid()) + "_";
  auto error = [&](NodeProperty p, double typical, double at_node_17) -> std::string {
    std::vector<double> v(288, typical);
    v[17] = at_node_17;
    const std::string file = dir + std::to_string(int(p)) + ".h5";
    auto f = h5::File::create(file);
    f.write("/field", {8, 6, 6}, v.data(), {"Pa", "test property field"});
    f.commit();
    Heterogeneity h;
    PropertyFieldSpec spec;
    spec.property = p;
    spec.hdf5_file = file;
    spec.hdf5_dataset = "/field";
    h.fields.push_back(spec);
    try {
      HeterogeneitySampler smp(h, s.bodies()[0], 1e-3);
      return "";
    } catch (const InvalidParameter& e) {
      return e.what();
    }
  };
  const double K = 4.9e10;
  EXPECT_EQ(error(NodeProperty::bulk_modulus, K, 1.), "");
  EXPECT_EQ(error(NodeProperty::density, 2650., 2650.), "");
  const std::string dense = error(NodeProperty::density, 2650., 3.7e10);
  EXPECT_NE(dense.find("node (0, 2, 5) = flat index 17 holds 3.7e+10"), std::string::npos) << dense;
  EXPECT_NE(dense.find("[0.001, 100000] kg/m^3"), std::string::npos) << dense;
  EXPECT_NE(dense.find("field_0/hdf5_dataset"), std::string::npos) << dense;
  EXPECT_NE(error(NodeProperty::bulk_modulus, K, 5e-324).find("flat index 17"), std::string::npos);
  EXPECT_NE(error(NodeProperty::bulk_modulus, K, 1e300).find("flat index 17"), std::string::npos);
  const std::string soft = error(NodeProperty::bulk_modulus, 37., 37.);
  EXPECT_NE(soft.find("its mean is 37"), std::string::npos) << soft;
  EXPECT_NE(error(NodeProperty::critical_stretch, 1e-3, 20.).find("flat index 17"),
            std::string::npos);
}

// Naive averaging of a per-realization HDF5 field ({r} in the file name): the constant put
// everywhere is the ensemble mean over all N realizations' fields (exact arithmetic here:
// fields 1, 2 and 6 with one node changed), not realization 0's spatial mean.
TEST(Heterogeneity, NaiveAverageOfPerRealizationFilesIsTheEnsembleMean) {
  const std::string dir = ::testing::TempDir() + "periscale_naive_" + std::to_string(::getpid());
  const double level[3] = {1., 2., 6.};
  double expected = 0.;
  for (int r = 0; r < 3; ++r) {
    std::vector<double> v(288, level[r] * 1e9);
    v[5] = 2. * level[r] * 1e9; // a non-uniform field: the spatial mean enters
    char name[64];
    std::snprintf(name, sizeof name, "_r%05d.h5", r);
    auto f = h5::File::create(dir + name);
    f.write("/field", {8, 6, 6}, v.data(), {"Pa", "test property field"});
    f.commit();
    expected += level[r] * 1e9 * 289. / 288. / 3.;
  }
  Heterogeneity h;
  PropertyFieldSpec f;
  f.property = NodeProperty::bulk_modulus;
  f.hdf5_file = dir + "_{r}.h5";
  f.hdf5_dataset = "/field";
  h.fields.push_back(f);
  ASSERT_TRUE(h.random());
  EXPECT_NEAR(h.naive_average(3).fields[0].mean(), expected, 1e-12 * expected);
  EXPECT_NEAR(h.naive_average(1).fields[0].mean(), 1e9 * 289. / 288., 1e-3); // N = 1: r0 only
}

#pragma once
// Statistics of fields on a lattice and of ensembles: sample moments, empirical covariance along
// axes and radially, estimated correlation length, ensemble means with standard errors.
#include "periscale/randomfields/lattice.h"

#include <cstddef>
#include <span>
#include <vector>

namespace periscale::randomfields {

struct SampleMoments {
  double mean = 0., variance = 0.; // variance with the (n - 1) divisor
  std::size_t n = 0;
};
SampleMoments sample_moments(std::span<const double> values);

// C(k) = mean over pairs at lag k along `axis` of (x_i - xbar)(x_{i+k} - xbar), k = 0..max_lag
// (lags in lattice steps; each lag divided by its own pair count).
std::vector<double> axis_covariance(std::span<const double> values, const Lattice& lattice,
                                    int axis, std::size_t max_lag);

struct RadialCovariance {
  std::vector<double> r;          // bin centres [m]
  std::vector<double> covariance; // pair-weighted mean of products in the bin
  std::vector<double> pairs;      // number of ordered pairs in the bin
};
// All lag vectors with |h| <= max_r, by FFT autocorrelation of the zero-padded field
// (exact pair sums, no wrap-around), binned by |h| in bins of width bin_width [m]; bin 0 is h=0.
RadialCovariance radial_covariance(std::span<const double> values, const Lattice& lattice,
                                   double max_r, double bin_width);

// l_c estimate, eq. (4), from a sampled covariance C(k) at lags k*spacing: trapezoidal
// integral of C(k)/C(0) up to its first non-positive value.
double estimate_correlation_length(std::span<const double> covariance, double spacing);

struct EnsembleSummary {
  double mean = 0., sd = 0., stderr = 0., ci95 = 0.; // ci95: half-width (Student t, n-1 dof)
  std::size_t n = 0;
};
// No samples: n = 0 and every statistic NaN (callers say "not detected", JSON null).
EnsembleSummary summarize(std::span<const double> samples);
// Element-wise summary of equally long sample vectors (e.g. covariance per lag over realizations).
std::vector<EnsembleSummary> summarize_elementwise(const std::vector<std::vector<double>>& samples);

// Two-sided one-sample Kolmogorov-Smirnov statistic D_n of samples against a CDF, and its
// asymptotic p-value (Kolmogorov distribution with the Stephens small-n correction).
struct KsResult {
  double statistic = 0., p_value = 0.;
};
template <class Cdf> KsResult ks_test(std::vector<double> samples, Cdf cdf);
double kolmogorov_p_value(double d, std::size_t n);

} // namespace periscale::randomfields

#include <algorithm>
#include <cmath>
namespace periscale::randomfields {
template <class Cdf> KsResult ks_test(std::vector<double> x, Cdf cdf) {
  std::sort(x.begin(), x.end());
  const double n = static_cast<double>(x.size());
  double d = 0.;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double F = cdf(x[i]);
    d = std::max({d, (i + 1) / n - F, F - i / n});
  }
  return {d, kolmogorov_p_value(d, x.size())};
}
} // namespace periscale::randomfields

#include "periscale/randomfields/statistics.h"

#include "periscale/core/errors.h"
#include "periscale/randomfields/circulant_embedding.h"

#include <fftw3.h>
#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace periscale::randomfields {

SampleMoments sample_moments(std::span<const double> v) {
  SampleMoments s;
  s.n = v.size();
  if (v.empty()) return s;
  double sum = 0.;
  for (double x : v) sum += x;
  s.mean = sum / v.size();
  double ss = 0.;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.variance = v.size() > 1 ? ss / (v.size() - 1) : 0.;
  return s;
}

std::vector<double> axis_covariance(std::span<const double> v, const Lattice& lat, int axis,
                                    std::size_t max_lag) {
  if (axis < 0 || axis >= lat.dim)
    throw InvalidParameter("axis_covariance(axis)", std::to_string(axis),
                           "[0, " + std::to_string(lat.dim - 1) + "]");
  if (v.size() != lat.size()) throw std::invalid_argument("axis_covariance: size mismatch");
  const std::size_t na = lat.n[axis];
  max_lag = std::min(max_lag, na - 1);
  const double mean = sample_moments(v).mean;
  const std::size_t stride = axis == 0 ? lat.n[1] * lat.n[2] : axis == 1 ? lat.n[2] : 1;
  std::vector<double> c(max_lag + 1, 0.);
  // Lines along the axis: every index whose axis coordinate is 0.
  const std::size_t lines = lat.size() / na;
  std::vector<double> line(na);
  for (std::size_t l = 0; l < lines; ++l) {
    // start index of line l: decompose l over the other axes
    std::size_t start;
    if (axis == 0)
      start = l;
    else if (axis == 1)
      start = (l / lat.n[2]) * lat.n[1] * lat.n[2] + l % lat.n[2];
    else
      start = l * lat.n[2];
    for (std::size_t i = 0; i < na; ++i) line[i] = v[start + i * stride] - mean;
    for (std::size_t k = 0; k <= max_lag; ++k) {
      double s = 0.;
      for (std::size_t i = 0; i + k < na; ++i) s += line[i] * line[i + k];
      c[k] += s;
    }
  }
  for (std::size_t k = 0; k <= max_lag; ++k) c[k] /= static_cast<double>(lines * (na - k));
  return c;
}

RadialCovariance radial_covariance(std::span<const double> v, const Lattice& lat, double max_r,
                                   double bin_width) {
  if (v.size() != lat.size()) throw std::invalid_argument("radial_covariance: size mismatch");
  require_in_range("radial_covariance(bin_width)", bin_width, 0., INFINITY, true, true);
  std::array<std::size_t, 3> p{1, 1, 1};
  for (int a = 0; a < 3; ++a)
    if (lat.n[a] > 1) p[a] = fast_fft_size(2 * lat.n[a], true);
  const std::size_t P = p[0] * p[1] * p[2];
  const std::size_t pc = p[2] / 2 + 1; // complex last dimension for r2c
  std::vector<double> x(P, 0.);
  const double mean = sample_moments(v).mean;
  for (std::size_t i = 0; i < lat.n[0]; ++i)
    for (std::size_t j = 0; j < lat.n[1]; ++j)
      for (std::size_t k = 0; k < lat.n[2]; ++k)
        x[(i * p[1] + j) * p[2] + k] = v[(i * lat.n[1] + j) * lat.n[2] + k] - mean;
  std::vector<fftw_complex> X(p[0] * p[1] * pc);
  int dims[3];
  int rank = 0;
  for (int a = 0; a < 3; ++a)
    if (p[a] > 1 || a == 2) dims[rank++] = static_cast<int>(p[a]);
  // (a trailing size-1 axis is kept so the r2c halving acts on the true last axis)
  fftw_plan fw = fftw_plan_dft_r2c(rank, dims, x.data(), X.data(), FFTW_ESTIMATE);
  fftw_plan bw = fftw_plan_dft_c2r(rank, dims, X.data(), x.data(), FFTW_ESTIMATE);
  // Re-fill: ESTIMATE does not overwrite, but be explicit about the data flow.
  fftw_execute(fw);
  for (auto& c : X) {
    c[0] = c[0] * c[0] + c[1] * c[1];
    c[1] = 0.;
  }
  fftw_execute(bw); // x now holds P * sum_pairs products at each (circular) lag
  fftw_destroy_plan(fw);
  fftw_destroy_plan(bw);

  const std::size_t nb = static_cast<std::size_t>(std::floor(max_r / bin_width + 0.5)) + 1;
  RadialCovariance out;
  out.r.resize(nb);
  out.covariance.assign(nb, 0.);
  out.pairs.assign(nb, 0.);
  std::vector<double> sum(nb, 0.);
  const long L[3] = {static_cast<long>(lat.n[0]), static_cast<long>(lat.n[1]),
                     static_cast<long>(lat.n[2])};
  long R[3];
  for (int a = 0; a < 3; ++a)
    R[a] = std::min(L[a] - 1, static_cast<long>(std::ceil((max_r + bin_width) / lat.spacing[a])));
  for (long di = -R[0]; di <= R[0]; ++di)
    for (long dj = -R[1]; dj <= R[1]; ++dj)
      for (long dk = -R[2]; dk <= R[2]; ++dk) {
        const double hx = di * lat.spacing[0], hy = dj * lat.spacing[1], hz = dk * lat.spacing[2];
        const double r = std::sqrt(hx * hx + hy * hy + hz * hz);
        if (r > max_r + 0.5 * bin_width) {
          if (dk > 0) break;
          continue;
        }
        const std::size_t b = static_cast<std::size_t>(std::floor(r / bin_width + 0.5));
        if (b >= nb) continue;
        const std::size_t ii = (di + static_cast<long>(p[0])) % p[0];
        const std::size_t jj = (dj + static_cast<long>(p[1])) % p[1];
        const std::size_t kk = (dk + static_cast<long>(p[2])) % p[2];
        const double pairs = double(L[0] - std::labs(di)) * double(L[1] - std::labs(dj)) *
                             double(L[2] - std::labs(dk));
        sum[b] += x[(ii * p[1] + jj) * p[2] + kk] / static_cast<double>(P);
        out.pairs[b] += pairs;
      }
  for (std::size_t b = 0; b < nb; ++b) {
    out.r[b] = b * bin_width;
    out.covariance[b] = out.pairs[b] > 0 ? sum[b] / out.pairs[b] : NAN;
  }
  return out;
}

double estimate_correlation_length(std::span<const double> c, double spacing) {
  if (c.empty() || !(c[0] > 0)) return NAN;
  double integral = 0.;
  for (std::size_t k = 1; k < c.size(); ++k) {
    const double a = c[k - 1] / c[0], b = c[k] / c[0];
    if (b <= 0) { // integrate linearly to the zero crossing and stop
      integral += 0.5 * a * (a / (a - b)) * spacing;
      return integral;
    }
    integral += 0.5 * (a + b) * spacing;
  }
  return integral;
}

EnsembleSummary summarize(std::span<const double> s) {
  EnsembleSummary e;
  const SampleMoments m = sample_moments(s);
  e.n = m.n;
  if (m.n == 0) { // nothing to average: never a 0 that reads as a measured value
    e.mean = e.sd = e.stderr = e.ci95 = NAN;
    return e;
  }
  e.mean = m.mean;
  e.sd = std::sqrt(m.variance);
  if (m.n > 1) {
    e.stderr = e.sd / std::sqrt(static_cast<double>(m.n));
    e.ci95 = gsl_cdf_tdist_Pinv(0.975, static_cast<double>(m.n - 1)) * e.stderr;
  }
  return e;
}

std::vector<EnsembleSummary> summarize_elementwise(const std::vector<std::vector<double>>& s) {
  if (s.empty()) return {};
  std::vector<EnsembleSummary> out(s[0].size());
  std::vector<double> col(s.size());
  for (std::size_t j = 0; j < out.size(); ++j) {
    for (std::size_t i = 0; i < s.size(); ++i) col[i] = s[i].at(j);
    out[j] = summarize(col);
  }
  return out;
}

double kolmogorov_p_value(double d, std::size_t n) {
  const double sn = std::sqrt(static_cast<double>(n));
  const double t = (sn + 0.12 + 0.11 / sn) * d; // Stephens (1970)
  if (t < 1e-3) return 1.;
  double p = 0.;
  for (int k = 1; k <= 200; ++k) {
    const double term = 2. * ((k % 2) ? 1. : -1.) * std::exp(-2. * k * k * t * t);
    p += term;
    if (std::abs(term) < 1e-16) break;
  }
  return std::clamp(p, 0., 1.);
}

} // namespace periscale::randomfields

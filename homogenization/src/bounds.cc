#include "periscale/homogenization/bounds.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace periscale::homogenization {

std::vector<double> invert(const std::vector<double>& A, int n) {
  std::vector<double> a = A, inv(std::size_t(n * n), 0.);
  for (int i = 0; i < n; ++i) inv[std::size_t(i * n + i)] = 1.;
  for (int c = 0; c < n; ++c) {
    int p = c;
    for (int r = c + 1; r < n; ++r)
      if (std::abs(a[std::size_t(r * n + c)]) > std::abs(a[std::size_t(p * n + c)])) p = r;
    if (std::abs(a[std::size_t(p * n + c)]) == 0.) throw std::runtime_error("singular tensor");
    for (int k = 0; k < n; ++k) {
      std::swap(a[std::size_t(c * n + k)], a[std::size_t(p * n + k)]);
      std::swap(inv[std::size_t(c * n + k)], inv[std::size_t(p * n + k)]);
    }
    const double d = a[std::size_t(c * n + c)];
    for (int k = 0; k < n; ++k) {
      a[std::size_t(c * n + k)] /= d;
      inv[std::size_t(c * n + k)] /= d;
    }
    for (int r = 0; r < n; ++r)
      if (r != c) {
        const double f = a[std::size_t(r * n + c)];
        for (int k = 0; k < n; ++k) {
          a[std::size_t(r * n + k)] -= f * a[std::size_t(c * n + k)];
          inv[std::size_t(r * n + k)] -= f * inv[std::size_t(c * n + k)];
        }
      }
  }
  return inv;
}

bool symmetric(const std::vector<double>& A, int n, double tol) {
  double mx = 0.;
  for (double x : A) mx = std::max(mx, std::abs(x));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < i; ++j)
      if (std::abs(A[std::size_t(i * n + j)] - A[std::size_t(j * n + i)]) > tol * mx) return false;
  return true;
}

bool positive_definite(const std::vector<double>& A, int n) {
  std::vector<double> L(std::size_t(n * n), 0.);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j <= i; ++j) {
      double s = 0.5 * (A[std::size_t(i * n + j)] + A[std::size_t(j * n + i)]);
      for (int k = 0; k < j; ++k) s -= L[std::size_t(i * n + k)] * L[std::size_t(j * n + k)];
      if (i == j) {
        if (!(s > 0)) return false;
        L[std::size_t(i * n + i)] = std::sqrt(s);
      } else
        L[std::size_t(i * n + j)] = s / L[std::size_t(j * n + j)];
    }
  return true;
}

bool loewner_geq(const std::vector<double>& A, const std::vector<double>& B, int n, double tol) {
  double mx = 0.;
  for (double x : A) mx = std::max(mx, std::abs(x));
  std::vector<double> D(A.size());
  for (std::size_t i = 0; i < A.size(); ++i) D[i] = A[i] - B[i];
  for (int i = 0; i < n; ++i) D[std::size_t(i * n + i)] += tol * mx; // semidefinite within tol
  return positive_definite(D, n);
}

double voigt_mean(double k0, double k1, double p1) {
  return (1 - p1) * k0 + p1 * k1;
}
double reuss_mean(double k0, double k1, double p1) {
  return 1. / ((1 - p1) / k0 + p1 / k1);
}

std::pair<double, double> hashin_shtrikman(double k0, double k1, double p1, int dim) {
  // Hashin & Shtrikman (1962) for conductivity in d dimensions:
  // k_HS(ref) = k_ref + p_o / (1/(k_o - k_ref) + p_ref/(d k_ref)), ref = the lower/higher phase
  auto hs = [&](double kr, double pr, double ko, double po) {
    if (ko == kr) return kr;
    return kr + po / (1. / (ko - kr) + pr / (dim * kr));
  };
  const double p0 = 1 - p1;
  const double a = hs(k0, p0, k1, p1), b = hs(k1, p1, k0, p0);
  return {std::min(a, b), std::max(a, b)};
}

IsotropicBounds hashin_shtrikman_elastic(const std::vector<double>& bulk_modulus,
                                         const std::vector<double>& shear_modulus,
                                         const std::vector<double>& fraction, int dim) {
  const std::size_t n = fraction.size();
  if (n == 0 || bulk_modulus.size() != n || shear_modulus.size() != n || (dim != 2 && dim != 3))
    throw std::invalid_argument("hashin_shtrikman_elastic: one K, G and fraction per phase");
  std::vector<double> K(n);
  for (std::size_t i = 0; i < n; ++i) // 2D plane strain: kappa = K + G/3
    K[i] = dim == 3 ? bulk_modulus[i] : bulk_modulus[i] + shear_modulus[i] / 3.;
  const double d = dim;
  auto harmonic_shifted = [&](const std::vector<double>& M, double shift) {
    double s = 0.;
    for (std::size_t i = 0; i < n; ++i) s += fraction[i] / (M[i] + shift);
    return 1. / s - shift;
  };
  auto H = [&](double k, double g) {
    return g * (d * k / 2. + (d + 1.) * (d - 2.) * g / d) / (k + 2. * g);
  };
  const double gmin = *std::min_element(shear_modulus.begin(), shear_modulus.end()),
               gmax = *std::max_element(shear_modulus.begin(), shear_modulus.end()),
               kmin = *std::min_element(K.begin(), K.end()),
               kmax = *std::max_element(K.begin(), K.end());
  const double a = 2. * (d - 1.) / d;
  IsotropicBounds b;
  b.bulk_lower = harmonic_shifted(K, a * gmin);
  b.bulk_upper = harmonic_shifted(K, a * gmax);
  b.shear_lower = harmonic_shifted(shear_modulus, H(kmin, gmin));
  b.shear_upper = harmonic_shifted(shear_modulus, H(kmax, gmax));
  return b;
}

double dilatational_modulus(const std::vector<double>& C, Physics p, int dim) {
  const int nv = voigt_size(p, dim);
  double s = 0.;
  if (p == Physics::scalar) {
    for (int i = 0; i < nv; ++i) s += C[std::size_t(i * nv + i)];
    return s / nv;
  }
  for (int i = 0; i < dim; ++i)
    for (int j = 0; j < dim; ++j) s += C[std::size_t(i * nv + j)];
  return s / (dim * dim);
}

double pressure_modulus(const std::vector<double>& S, Physics p, int dim) {
  const int nv = voigt_size(p, dim);
  double s = 0.;
  if (p == Physics::scalar) {
    for (int i = 0; i < nv; ++i) s += S[std::size_t(i * nv + i)];
    return nv / s;
  }
  for (int i = 0; i < dim; ++i)
    for (int j = 0; j < dim; ++j) s += S[std::size_t(i * nv + j)];
  return 1. / s;
}

double shear_modulus_d(const std::vector<double>& C, int dim) {
  const int nv = dim == 2 ? 3 : 6;
  double s = 0.;
  for (int i = dim; i < nv; ++i) s += C[std::size_t(i * nv + i)];
  return s / (nv - dim);
}

double shear_modulus_t(const std::vector<double>& S, int dim) {
  const int nv = dim == 2 ? 3 : 6;
  double s = 0.;
  for (int i = dim; i < nv; ++i) s += S[std::size_t(i * nv + i)];
  return (nv - dim) / s;
}

} // namespace periscale::homogenization

#include "periscale/homogenization/bounds.h"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace periscale::homogenization {

namespace {
// Row-major n x n views of the tensors the window solver returns (Voigt/Mandel matrices).
using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
Eigen::Map<const Matrix> view(const std::vector<double>& A, int n) {
  if (A.size() != std::size_t(n) * std::size_t(n))
    throw std::invalid_argument("tensor of " + std::to_string(A.size()) + " entries is not " +
                                std::to_string(n) + " x " + std::to_string(n));
  return {A.data(), n, n};
}
} // namespace

std::vector<double> invert(const std::vector<double>& A, int n) {
  const Eigen::FullPivLU<Matrix> lu(view(A, n));
  if (!lu.isInvertible()) throw std::runtime_error("singular tensor");
  std::vector<double> inv(A.size());
  Eigen::Map<Matrix>(inv.data(), n, n) = lu.inverse();
  return inv;
}

bool symmetric(const std::vector<double>& A, int n, double tol) {
  const auto M = view(A, n);
  return (M - M.transpose()).cwiseAbs().maxCoeff() <= tol * M.cwiseAbs().maxCoeff();
}

std::vector<double> symmetric_part(const std::vector<double>& A, int n, double* asymmetry) {
  std::vector<double> S(A.size());
  double skew = 0., diag = 0.;
  for (int i = 0; i < n; ++i) {
    diag = std::max(diag, std::abs(A[std::size_t(i * n + i)]));
    for (int j = 0; j < n; ++j) {
      const double a = A[std::size_t(i * n + j)], b = A[std::size_t(j * n + i)];
      S[std::size_t(i * n + j)] = 0.5 * (a + b);
      skew = std::max(skew, std::abs(a - b));
    }
  }
  if (asymmetry) *asymmetry = diag > 0. ? skew / diag : skew;
  return S;
}

bool positive_definite(const std::vector<double>& A, int n) {
  const auto M = view(A, n);
  const Matrix sym = 0.5 * (M + M.transpose());
  return Eigen::LLT<Matrix>(sym).info() == Eigen::Success; // Cholesky exists
}

bool loewner_geq(const std::vector<double>& A, const std::vector<double>& B, int n, double tol) {
  // A >= B in the Loewner order: A - B positive semidefinite (within tol of max |A|)
  const auto MA = view(A, n);
  Matrix D = MA - view(B, n);
  D.diagonal().array() += tol * MA.cwiseAbs().maxCoeff();
  const Matrix sym = 0.5 * (D + D.transpose());
  return Eigen::LLT<Matrix>(sym).info() == Eigen::Success;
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

std::pair<double, double> hashin_shtrikman(const std::vector<double>& k,
                                           const std::vector<double>& c, int dim) {
  if (k.size() != c.size() || k.empty())
    throw std::invalid_argument("hashin_shtrikman: one volume fraction per phase");
  // k_HS(k*) = [sum c_i / (k_i + (d-1) k*)]^-1 - (d-1) k*, k* = min k (lower), max k (upper)
  auto hs = [&](double ks) {
    double s = 0.;
    for (std::size_t i = 0; i < k.size(); ++i) s += c[i] / (k[i] + (dim - 1) * ks);
    return 1. / s - (dim - 1) * ks;
  };
  double lo = INFINITY, hi = -INFINITY;
  for (std::size_t i = 0; i < k.size(); ++i)
    if (c[i] > 0.) {
      lo = std::min(lo, k[i]);
      hi = std::max(hi, k[i]);
    }
  return {hs(lo), hs(hi)};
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
  // isotropic projection: G = (C_ijij - C_iijj / d) / ((d - 1)(d + 2)); Voigt C with tensor
  // shear entries (C_44 = C_2323), so C_ijij = sum of the normal diagonal + 2 x the shear one
  const int nv = dim == 2 ? 3 : 6;
  double cijij = 0., ciijj = 0.;
  for (int i = 0; i < dim; ++i) {
    cijij += C[std::size_t(i * nv + i)];
    for (int j = 0; j < dim; ++j) ciijj += C[std::size_t(i * nv + j)];
  }
  for (int i = dim; i < nv; ++i) cijij += 2. * C[std::size_t(i * nv + i)];
  return (cijij - ciijj / dim) / ((dim - 1) * (dim + 2));
}

double shear_modulus_t(const std::vector<double>& S, int dim) {
  // isotropic projection of the compliance: 1 / (2G) = 2 (S_ijij - S_iijj / d) / ((d - 1)(d +
  // 2)); Voigt S with engineering shear (S_44 = 4 S_2323), so S_ijij = normal diagonal + shear
  // diagonal / 2
  const int nv = dim == 2 ? 3 : 6;
  double sijij = 0., siijj = 0.;
  for (int i = 0; i < dim; ++i) {
    sijij += S[std::size_t(i * nv + i)];
    for (int j = 0; j < dim; ++j) siijj += S[std::size_t(i * nv + j)];
  }
  for (int i = dim; i < nv; ++i) sijij += 0.5 * S[std::size_t(i * nv + i)];
  return (dim - 1) * (dim + 2) / (4. * (sijij - siijj / dim));
}

} // namespace periscale::homogenization

// The Ogden law through matrix functions of C (see hyperelastic.h); one material point
// (hyperelastic_point) and the affine uniaxial reference (affine_uniaxial) of finite_strain.h.
#include "hyperelastic.h"

#include "periscale/core/errors.h"
#include "periscale/homogenization/finite_strain.h"

#include <deal.II/base/symmetric_tensor.h>

namespace periscale::homogenization::detail {

using namespace dealii;

Law Law::of(const Phase& ph) {
  Law l;
  l.G = ph.shear_modulus;
  l.K = ph.bulk_modulus;
  l.L = ph.bulk_modulus - 2. * ph.shear_modulus / 3.;
  if (!ph.ogden()) return l;
  l.kind = ph.ogden_isochoric ? Kind::ogden_isochoric : Kind::ogden_coupled;
  l.terms = int(ph.ogden_mu.size());
  for (int p = 0; p < l.terms; ++p) {
    l.mu[std::size_t(p)] = ph.ogden_mu[std::size_t(p)];
    l.alpha[std::size_t(p)] = ph.ogden_alpha[std::size_t(p)];
    l.mu_sum += ph.ogden_mu[std::size_t(p)];
  }
  return l;
}

namespace {
// Q diag(d) Q^T
T3 spectral(const T3& Q, const std::array<double, 3>& d) {
  T3 A;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double s = 0.;
      for (int a = 0; a < 3; ++a) s += Q[i][a] * d[std::size_t(a)] * Q[j][a];
      A[i][j] = s;
    }
  return A;
}
// (c_a^beta - c_b^beta) / (c_a - c_b), and beta c^(beta - 1) at c_a = c_b: with r = c_a / c_b,
// c_b^(beta - 1) (r^beta - 1) / (r - 1) in expm1 / log1p form, accurate as c_a -> c_b
double divided_power(double ca, double cb, double beta) {
  if (ca == cb) return beta * std::pow(cb, beta - 1.);
  const double x = std::log1p((ca - cb) / cb);
  return std::pow(cb, beta - 1.) * std::expm1(beta * x) / std::expm1(x);
}
} // namespace

Ogden::Ogden(const T3& F, const Law& law) : law_(law), F_(F) {
  const T3 C = transpose(F) * F;
  const auto ev = eigenvectors(symmetrize(C), SymmetricTensorEigenvectorMethod::jacobi);
  std::array<double, 3> lc{}, inv{};
  for (int a = 0; a < 3; ++a) {
    c_[std::size_t(a)] = ev[std::size_t(a)].first;
    for (int i = 0; i < 3; ++i) Q_[i][a] = ev[std::size_t(a)].second[i];
    lc[std::size_t(a)] = std::log(c_[std::size_t(a)]);
    inv[std::size_t(a)] = 1. / c_[std::size_t(a)];
  }
  lnJ_ = std::log(determinant(F));
  Cinv_ = spectral(Q_, inv);
  const bool iso = law.kind == Law::Kind::ogden_isochoric;
  T3 S;
  double W = 0.;
  for (std::size_t p = 0; p < std::size_t(law.terms); ++p) {
    const double m = law.mu[p], al = law.alpha[p], beta = 0.5 * al - 1.;
    std::array<double, 3> cb{};
    double T = 0., w = 0.;
    for (std::size_t a = 0; a < 3; ++a) {
      cb[a] = std::exp(beta * lc[a]);
      T += std::exp(0.5 * al * lc[a]);
      // lambda_a^alpha - 1 (isochoric: lambdabar_a^alpha - 1), without cancellation near F = I
      w += std::expm1(0.5 * al * lc[a] - (iso ? al * lnJ_ / 3. : 0.));
      for (std::size_t b = 0; b < 3; ++b)
        divided_[p][3 * a + b] = divided_power(c_[a], c_[b], beta);
    }
    Cb_[p] = spectral(Q_, cb);
    T_[p] = T;
    W += m / al * w;
    if (iso) {
      Jf_[p] = std::exp(-al * lnJ_ / 3.);
      S += m * Jf_[p] * (Cb_[p] - (T / 3.) * Cinv_);
    } else {
      S += m * Cb_[p];
    }
  }
  if (iso) {
    S += law.K * lnJ_ * Cinv_;
    W += 0.5 * law.K * lnJ_ * lnJ_;
  } else {
    S += (law.L * lnJ_ - law.mu_sum) * Cinv_;
    W += -law.mu_sum * lnJ_ + 0.5 * law.L * lnJ_ * lnJ_;
  }
  S_ = S;
  W_ = W;
  P_ = F * S;
}

T3 Ogden::tangent(const T3& H) const {
  // dP = H S + F dS, dS = dS/dC : dC, dC = H^T F + F^T H
  const T3 dC = transpose(H) * F_ + transpose(F_) * H;
  const T3 dCq = transpose(Q_) * dC * Q_;
  const double dlnJ = 0.5 * scalar_product(Cinv_, dC);
  const T3 dCinv = -(Cinv_ * dC * Cinv_);
  const bool iso = law_.kind == Law::Kind::ogden_isochoric;
  T3 dS;
  for (std::size_t p = 0; p < std::size_t(law_.terms); ++p) {
    T3 M; // d C^beta (Daleckii-Krein)
    for (std::size_t a = 0; a < 3; ++a)
      for (std::size_t b = 0; b < 3; ++b) M[a][b] = divided_[p][3 * a + b] * dCq[a][b];
    M = Q_ * M * transpose(Q_);
    const double m = law_.mu[p], al = law_.alpha[p];
    if (iso) {
      const double dT = 0.5 * al * scalar_product(Cb_[p], dC);
      dS += m * Jf_[p] *
            (-(al / 3.) * dlnJ * (Cb_[p] - (T_[p] / 3.) * Cinv_) + M - (dT / 3.) * Cinv_ -
             (T_[p] / 3.) * dCinv);
    } else {
      dS += m * M;
    }
  }
  if (iso)
    dS += law_.K * dlnJ * Cinv_ + law_.K * lnJ_ * dCinv;
  else
    dS += law_.L * dlnJ * Cinv_ + (law_.L * lnJ_ - law_.mu_sum) * dCinv;
  return H * S_ + F_ * dS;
}

} // namespace periscale::homogenization::detail

namespace periscale::homogenization {

using detail::Law;
using detail::PointLaw;

HyperelasticPoint hyperelastic_point(const Phase& ph, const std::array<double, 9>& F) {
  ph.validate(ph.name);
  detail::T3 F3;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) F3[i][j] = F[std::size_t(3 * i + j)];
  if (!(determinant(F3) > 0.))
    throw InvalidParameter("hyperelastic_point(F)", format_double(determinant(F3)), "det F > 0");
  const Law law = Law::of(ph);
  const PointLaw<3> s(F3, law);
  HyperelasticPoint out;
  out.energy = s.W();
  const detail::T3 P = s.P();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out.nominal_stress[std::size_t(3 * i + j)] = P[i][j];
  for (int k = 0; k < 3; ++k)
    for (int l = 0; l < 3; ++l) {
      detail::T3 H;
      H[k][l] = 1.;
      const detail::T3 dP = s.tangent(H);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) out.tangent[std::size_t(27 * i + 9 * j + 3 * k + l)] = dP[i][j];
    }
  return out;
}

UniaxialState affine_uniaxial(double lambda, const std::vector<Phase>& phases,
                              const std::vector<double>& c, int dim) {
  if (phases.size() != c.size() || phases.empty())
    throw InvalidParameter("fractions", std::to_string(c.size()), "one per phase");
  if (dim != 2 && dim != 3) throw InvalidParameter("dim", std::to_string(dim), "2 or 3");
  // F = diag(lambda, l2, l2) (3D; isotropic phases keep the lateral stretches equal) or
  // diag(lambda, l2, 1) (plane strain); Newton on sum_i c_i P_22,i(l2) = 0
  auto at = [&](double l2, double& P11, double& P22, double& dP22, double& W) {
    P11 = P22 = dP22 = W = 0.;
    const std::array<double, 9> F{lambda, 0., 0., 0., l2, 0., 0., 0., dim == 3 ? l2 : 1.};
    for (std::size_t i = 0; i < phases.size(); ++i) {
      const auto s = hyperelastic_point(phases[i], F);
      P11 += c[i] * s.nominal_stress[0];
      P22 += c[i] * s.nominal_stress[4];
      // d P_22 / d l2: A_2222 (+ A_2233 in 3D)
      dP22 += c[i] * (s.tangent[27 * 1 + 9 * 1 + 3 * 1 + 1] +
                      (dim == 3 ? s.tangent[27 * 1 + 9 * 1 + 3 * 2 + 2] : 0.));
      W += c[i] * s.energy;
    }
  };
  double l2 = 1., P11, P22, dP22, W;
  for (int it = 0; it < 100; ++it) {
    at(l2, P11, P22, dP22, W);
    const double step = P22 / dP22;
    l2 -= step;
    if (std::abs(step) < 1e-15) break;
  }
  at(l2, P11, P22, dP22, W);
  return {l2, P11, W};
}

} // namespace periscale::homogenization

// Hyperelastic phase laws of the finite-strain windows (finite_strain.h): the response at one
// quadrature point, W(F), P = dW/dF and the tangent's action dP = A : H.
//  - neo-Hookean: W = G/2 (I1 - 3 - 2 ln J) + L/2 (ln J)^2, closed forms in dim (2D: plane
//    strain, F33 = 1);
//  - Ogden (N terms, mu_p, alpha_p), on the principal stretches through matrix functions of
//    C = F^T F: tr C^(alpha/2) = sum_a lambda_a^alpha, d tr C^(a/2) / dC = a/2 C^(a/2 - 1), and
//    the derivative of C^beta by the Daleckii-Krein formula Q (G o (Q^T dC Q)) Q^T, G_ab the
//    divided difference (c_a^beta - c_b^beta) / (c_a - c_b) evaluated as
//    c_b^(beta-1) expm1(beta x) / expm1(x), x = log1p((c_a - c_b) / c_b): exact to round-off at
//    equal, nearly equal and distinct stretches (no perturbation, no case switch but c_a == c_b);
//      coupled:   W = sum_p mu_p/alpha_p (sum_a lambda_a^alpha_p - 3) - (sum_p mu_p) ln J
//                 + L/2 (ln J)^2 (stress-free at F = I); one term alpha = 2 is the neo-Hookean
//                 law above;
//      isochoric: W = sum_p mu_p/alpha_p (sum_a lambdabar_a^alpha_p - 3) + K/2 (ln J)^2,
//                 lambdabar_a = J^(-1/3) lambda_a (the decoupled form).
//    Both linearize to the isotropic phase of shear modulus G = sum_p mu_p alpha_p / 2 and
//    bulk modulus K (L = K - 2G/3). Evaluated in
//    3x3 (2D: F33 = 1, the in-plane block of P and of dP for in-plane H).
#pragma once

#include "periscale/homogenization/microstructure.h"

#include <deal.II/base/tensor.h>

#include <array>
#include <cmath>
#include <optional>

namespace periscale::homogenization::detail {

using T3 = dealii::Tensor<2, 3>;

struct Law {
  enum class Kind { neo_hookean, ogden_coupled, ogden_isochoric } kind = Kind::neo_hookean;
  double G = 1., L = 1., K = 1.; // shear modulus, Lame constant, bulk modulus [Pa]
  double mu_sum = 0.;            // sum_p mu_p [Pa]
  static constexpr int max_terms = 8;
  int terms = 0;
  std::array<double, max_terms> mu{}, alpha{};
  static Law of(const Phase& ph);
};

// The Ogden response at F (3x3, det F > 0 checked by the caller).
class Ogden {
public:
  Ogden(const T3& F, const Law& law);
  const T3& P() const { return P_; }
  double W() const { return W_; }
  T3 tangent(const T3& H) const;

private:
  const Law& law_;
  T3 F_, S_, Q_, Cinv_;
  std::array<double, 3> c_{};
  double lnJ_ = 0.;
  std::array<T3, Law::max_terms> Cb_;                           // C^(alpha_p/2 - 1)
  std::array<double, Law::max_terms> T_{}, Jf_{};               // tr C^(alpha/2), J^(-alpha/3)
  std::array<std::array<double, 9>, Law::max_terms> divided_{}; // G_ab per term
  T3 P_;
  double W_ = 0.;
};

// neo-Hookean closed form in dim (2D: plane strain)
template <int dim> struct NeoHooke {
  using T2 = dealii::Tensor<2, dim>;
  T2 P, FinvT;
  double W = 0., lnJ = 0., J = 0.;
  double G, L;
  NeoHooke(const T2& F, const Law& law) : G(law.G), L(law.L) {
    J = determinant(F);
    FinvT = transpose(invert(F));
    lnJ = std::log(J);
    P = G * (F - FinvT) + L * lnJ * FinvT;
    W = 0.5 * G * (scalar_product(F, F) + (dim == 2 ? 1. : 0.) - 3. - 2. * lnJ) +
        0.5 * L * lnJ * lnJ;
  }
  T2 tangent(const T2& H) const {
    // A_iJkL H_kL = G H + (G - L ln J) F^-T H^T F^-T + L tr(F^-1 H) F^-T
    return G * H + (G - L * lnJ) * (FinvT * transpose(H) * FinvT) +
           L * scalar_product(FinvT, H) * FinvT;
  }
};

template <int dim> T3 embed(const dealii::Tensor<2, dim>& A, double a33) {
  T3 B;
  for (int i = 0; i < dim; ++i)
    for (int j = 0; j < dim; ++j) B[i][j] = A[i][j];
  if (dim == 2) B[2][2] = a33;
  return B;
}
template <int dim> dealii::Tensor<2, dim> block(const T3& B) {
  dealii::Tensor<2, dim> A;
  for (int i = 0; i < dim; ++i)
    for (int j = 0; j < dim; ++j) A[i][j] = B[i][j];
  return A;
}

// One quadrature point of any law: energy, nominal stress, tangent action.
template <int dim> class PointLaw {
public:
  using T2 = dealii::Tensor<2, dim>;
  PointLaw(const T2& F, const Law& law) {
    if (law.kind == Law::Kind::neo_hookean)
      nh_.emplace(F, law);
    else
      og_.emplace(embed<dim>(F, 1.), law);
  }
  T2 P() const { return nh_ ? nh_->P : block<dim>(og_->P()); }
  double W() const { return nh_ ? nh_->W : og_->W(); }
  T2 tangent(const T2& H) const {
    return nh_ ? nh_->tangent(H) : block<dim>(og_->tangent(embed<dim>(H, 0.)));
  }

private:
  std::optional<NeoHooke<dim>> nh_;
  std::optional<Ogden> og_;
};

} // namespace periscale::homogenization::detail

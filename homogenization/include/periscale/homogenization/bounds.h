#pragma once
// Classical bounds and tensor reductions for the hierarchy of paper eq. (21) and Fig. 4:
// Voigt / Reuss (delta = 1), Hashin-Shtrikman, the exact 2D checkerboard value, isotropic
// reductions K^d, K^t of apparent tensors for the peridynamic pipeline, and small dense
// linear algebra on Voigt matrices.
#include "periscale/homogenization/apparent.h"

#include <vector>

namespace periscale::homogenization {

std::vector<double> invert(const std::vector<double>& A, int n); // throws if singular
bool symmetric(const std::vector<double>& A, int n, double rel_tol);
// (A + A^T) / 2, exactly symmetric; *asymmetry (if given) = max |A_ij - A_ji| / max |A_ii|.
std::vector<double> symmetric_part(const std::vector<double>& A, int n,
                                   double* asymmetry = nullptr);
bool positive_definite(const std::vector<double>& A, int n); // Cholesky
// A - B positive semidefinite within rel_tol * |A| (the "A >= B" of eq. (21)).
bool loewner_geq(const std::vector<double>& A, const std::vector<double>& B, int n, double rel_tol);

// Scalar two-phase bounds (conductivity), volume fraction p1 of phase 1, dimension dim.
double voigt_mean(double k0, double k1, double p1);
double reuss_mean(double k0, double k1, double p1);
std::pair<double, double> hashin_shtrikman(double k0, double k1, double p1, int dim);
// The same for N phases of conductivities k_i, volume fractions c_i (sum 1), in the form
//   k_HS(k*) = [sum c_i / (k_i + (d-1) k*)]^-1 - (d-1) k*,  k* = min k_i (lower), max k_i (upper)
// (Hashin & Shtrikman 1962, the d-dimensional form as in Torquato, Random Heterogeneous
// Materials, 2002); phases of zero fraction do not set k*. Two phases: equal to the two-phase
// form above.
std::pair<double, double> hashin_shtrikman(const std::vector<double>& k,
                                           const std::vector<double>& c, int dim);

// Hashin-Shtrikman bounds for a multi-phase mixture of isotropic phases (bulk moduli K_i of 3D
// elasticity, shear moduli G_i, volume fractions c_i), in the Walpole (1966) form that holds
// whatever the ordering of K and G among the phases, in d dimensions:
//   K_HS(G*) = [sum c_i / (K_i + 2(d-1)/d G*)]^-1 - 2(d-1)/d G*,  G* = min G (lower), max G (upper)
//   G_HS(H*) = [sum c_i / (G_i + H*)]^-1 - H*,  H(K, G) = G (d K/2 + (d+1)(d-2) G/d) / (K + 2G),
//              H* from (min K, min G) (lower) and (max K, max G) (upper).
// dim = 2 is plane strain (transversely isotropic fibres, Hashin 1965): the bulk modulus is then
// the plane-strain area modulus kappa = K + G/3, as dilatational_modulus() returns for 2D
// elasticity; in 3D it is K. Equal shear moduli make the bulk bounds coincide: the exact
// effective modulus of any geometry (Hill 1963).
struct IsotropicBounds {
  double bulk_lower = 0., bulk_upper = 0., shear_lower = 0., shear_upper = 0.;
};
IsotropicBounds hashin_shtrikman_elastic(const std::vector<double>& bulk_modulus,
                                         const std::vector<double>& shear_modulus,
                                         const std::vector<double>& fraction, int dim);

// Isotropic reductions: K^d = (1/dim^2) sum_ij C_iijj (response to pure dilatation);
// K^t = 1 / sum_ij S_iijj (response to pure pressure). In 2D these are area bulk moduli of
// plane strain; for scalar problems the mean diagonal of C (resp. 1/mean diagonal of S).
double dilatational_modulus(const std::vector<double>& C, Physics p, int dim);
double pressure_modulus(const std::vector<double>& S, Physics p, int dim);
// Shear moduli: the isotropic projections (the isotropic tensor nearest in the Frobenius norm,
// with K^d above the same projection's bulk part): G^d = (C_ijij - C_iijj / d) / ((d-1)(d+2))
// from C, and from S the G of the nearest isotropic compliance, 1/(2 G^t) = 2 (S_ijij -
// S_iijj / d) / ((d-1)(d+2)). Both use the normal block as well as the shear diagonal (an
// earlier version averaged only the shear diagonal, C_44..C_66, which ignores (C_11 - C_12)/2).
// Exact for an isotropic tensor; linear in C resp. S, so the Voigt/Reuss and d/t orders carry
// over: G^t <= G^d.
double shear_modulus_d(const std::vector<double>& C, int dim);
double shear_modulus_t(const std::vector<double>& S, int dim);

} // namespace periscale::homogenization

#pragma once
// Finite-elasticity windows (paper Fig. 4c): a random composite of compressible hyperelastic
// phases (neo-Hookean or Ogden) under a macroscopic uniaxial stress state (mean stretch lambda
// along x prescribed, the other mean nominal stresses zero), 2D plane strain on pixels or 3D on
// voxels (hexahedra), total Lagrangian, Q1 elements, Newton with the consistent tangent and load
// stepping (step-44 style, without its three-field treatment: the phases are compressible).
//
// Phase laws (homogenization/src/hyperelastic.h, one per Phase): neo-Hookean
// W = G/2 (I1 - 3 - 2 ln J) + L/2 (ln J)^2 (L = K - 2G/3; plane strain: F33 = 1); N-term Ogden
// (Phase::ogden_mu, ogden_alpha) in a coupled form that contains that neo-Hookean law (one term,
// alpha = 2) or in the isochoric form sum_p mu_p/alpha_p (sum_a lambdabar_a^alpha_p - 3) +
// K/2 (ln J)^2. Ogden stresses and tangents come from matrix functions of C with the Daleckii-
// Krein derivative, exact at equal and nearly equal principal stretches. Every law linearizes
// to the isotropic phase of the same K and G that solve_window uses, which the tests use.
//
// Boundary conditions, all with <F>_11 = lambda and the other macroscopic nominal stresses 0:
//   d   u = (Fbar - I) X on the whole boundary, Fbar = diag(lambda, lambda_2[, lambda_3]); the
//       lateral stretches are unknowns of the Newton system with <P>_22 (= <P>_33) = 0.
//   dt  x faces: u_x = (lambda - 1) X, zero tangential traction; the other faces traction-free
//       (the lateral translations and, in 3D, the rotation about x pinned at two nodes).
//   t   dead-load traction P N with Pbar = diag(P, 0, 0) on the whole boundary; P is an unknown
//       of the Newton system with <F>_11 = lambda (rigid motions removed by a minimal pin).
// The macroscopic unknowns are solved with the displacements (a bordered Newton system: one
// factorization, or one AMG, and 1 + the unknowns' solves per iteration). Each condition is the
// minimum of <W> over a set of fields with <F>_11 = lambda, and the sets are nested (d within dt
// within t), so at every lambda W^d >= W^dt >= W^t per window (for the minimizers Newton finds,
// i.e. away from instabilities). The Hill-Mandel condition in its finite-strain form
// <P : dF> = Pbar : d<F> holds for all three (pointwise (t - Pbar N) . (du - dFbar X) = 0 on the
// boundary) and is evaluated at every load step, summed over its increments, as
// <P : (F_k - F_k-1)> - Pbar_11 (lambda_k - lambda_k-1).
// Load steps: equal steps in lambda; an increment whose Newton iteration does not converge
// (or meets J <= 0) is restored and halved, down to the step / 2^max_step_halvings, and grows
// back after a success; past that the run stops with an InvalidParameter naming the step.
#include "periscale/homogenization/apparent.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace periscale::homogenization {

struct FiniteStrainOptions {
  double max_stretch = 1.2; // final lambda (> 1: tension; < 1: compression, > 0.5)
  int load_steps = 4;       // equal stretch steps (responses reported at each)
  int max_newton_iterations = 30;
  double newton_tolerance = 1e-11; // on max |du| / window edge
  // a load step whose increment does not converge is cut in half, up to this many times (the
  // step's values are still reported at its end, with the increments it took)
  int max_step_halvings = 8;
  // past that: true, the solve throws (InvalidParameter naming the step); false, that
  // condition's response ends there (StretchResponse::failure, NaN for the steps not reached)
  // and the other conditions go on, so that one hard window does not end an ensemble
  bool stop_on_failure = true;
  // Newton's linear systems: UMFPACK (direct) or CG + AMG (iterative); automatic: direct in 2D
  // and for 3D windows of at most direct_max_dofs_3d DoFs
  enum class LinearSolver { automatic, direct, iterative } linear_solver = LinearSolver::automatic;
  std::size_t direct_max_dofs_3d = 3000;
  double cg_relative_tolerance = 1e-12;
};

struct StretchResponse {
  BoundaryCondition bc = BoundaryCondition::d;
  std::vector<double> stretch;           // lambda per step (step 0: 1)
  std::vector<double> nominal_stress;    // macroscopic P_11 [Pa]
  std::vector<double> lateral_stretch;   // <F>_22
  std::vector<double> lateral_stretch_z; // <F>_33 (3D; 1 in plane strain)
  std::vector<double> energy;            // <W> [J/m^3]
  std::vector<double> hill_mandel;       // |<P:dF> - Pbar_11 dlambda| / |Pbar_11 dlambda| per step
  std::vector<int> newton_iterations;    // per step, summed over increments and the secant (2D d,
                                         // t) or Broyden (3D d) evaluations
  std::vector<int> increments;           // per step: 1, or more where the step was cut
  double seconds = 0.;
  // why the condition stopped short of max_stretch (stop_on_failure = false; empty: it did not)
  std::string failure;
  double failed_at_stretch = NAN; // the last stretch it reached
};

struct FiniteStrainResult {
  std::vector<StretchResponse> responses; // one per requested BC, in order
  std::size_t dofs = 0;
  bool direct = true;     // the linear solver used (see FiniteStrainOptions::linear_solver)
  long cg_iterations = 0; // iterative: summed over every Newton step
  double seconds = 0.;
  const StretchResponse& get(BoundaryCondition bc) const;
};

// 2D (plane strain) or 3D (m.dim); throws InvalidParameter for bad options or phases, or when
// Newton does not converge (with the step and the condition).
// The checks solve_finite_strain_window makes before it solves (InvalidParameter).
void validate_finite_strain(const Microstructure& m, const FiniteStrainOptions& o);
FiniteStrainResult solve_finite_strain_window(const Microstructure& m, const FiniteStrainOptions& o,
                                              const std::vector<BoundaryCondition>& bcs);

// References without a window: phases of volume fractions c_i all under the same
// F = diag(lambda, lambda_2), lambda_2 from sum c_i P_22,i = 0 (plane-strain uniaxial stress).
// One phase: its exact homogeneous response (naive averaging: the phase of averaged moduli).
// Several: the affine (Voigt-type) bound; that field is admissible under d, so every window's
// W^d, and by the concavity of the minimum the ensemble mean <W^d>, lie below it.
struct UniaxialState {
  double lateral_stretch = 1., nominal_stress = 0., energy = 0.;
};
UniaxialState affine_uniaxial(double lambda, const std::vector<Phase>& phases,
                              const std::vector<double>& fractions, int dim = 2);

// One material point of a phase's law (3x3, row-major F_iJ; plane strain is F33 = 1): the
// energy density W [J/m^3], the nominal stress P_iJ = dW/dF_iJ [Pa] and the tangent
// A_iJkL = dP_iJ / dF_kL [Pa] at index 27 i + 9 J + 3 k + L.
struct HyperelasticPoint {
  double energy = 0.;
  std::array<double, 9> nominal_stress{};
  std::array<double, 81> tangent{};
};
HyperelasticPoint hyperelastic_point(const Phase& phase, const std::array<double, 9>& F);

// Consistent-tangent check: at a random displacement field of the given amplitude [pixels], the
// assembled tangent times a random direction against the central difference of the residual;
// returns the relative difference (max norm).
double finite_strain_tangent_error(const Microstructure& m, double amplitude, std::uint64_t seed);

} // namespace periscale::homogenization

#pragma once
// Apparent (mesoscale) properties of a window under the Hill-Mandel boundary conditions of
// paper eqs. (18)-(20), computed with deal.II (Q1 elements aligned with pixels):
//   d  (uniform displacement / potential gradient, essential): <eps> = eps0  -> C^d_delta
//   t  (uniform traction / flux, natural): <sigma> = sigma0                  -> S^t_delta
//   dt (mixed-orthogonal): per face and component either u = eps0 x or t = sigma0 n, so that
//      (t - sigma0 n).(u - eps0 x) = 0 pointwise                             -> C^dt_delta
// Tensors in Voigt form with engineering shear strains (n_v = dim for scalar problems,
// 3 in plane strain, 6 in 3D): sigma_v = C eps_v and energy density sigma_v . eps_v. One
// unit load case per Voigt component (unit eps0 for d and dt, unit sigma0 for t); the apparent
// tensor is the symmetric part C = (M + M^T) / 2 of a response matrix M over the load cases:
//   d, t: M = <sigma> <eps>^-1. Every load case is the same linear problem, so M is symmetric
//         by reciprocity (Betti) to the solver tolerance and symmetrizing removes round-off.
//   dt:   M = <sigma> eps0^-1, i.e. column k = <sigma> of the unit load eps0 = e_k: defined from
//         energy, M_kk = <sigma . eps> of load case k (the mixed Hill-Mandel identity
//         <sigma . eps> = <sigma> . eps0, checked as `hill_mandel`). Loads that share a constraint
//         pattern (the normal loads of elasticity) are one linear problem, so their block of M
//         is symmetric by reciprocity; each shear load has its own pattern, and M_kl, M_lk from
//         different patterns differ (0.3-1.9 % of C11 measured). C keeps the energies on the
//         diagonal and takes the mean of the two cross responses; the dropped skew part is
//         reported as `asymmetry`. The former <sigma> <eps>^-1 was neither symmetric nor equal
//         to the energies on its diagonal (dt leaves off-axis mean strains free, <eps> != eps0).
//
// Formulation: u = eps0 x + w (d and dt: the lifting carries the load, w = 0 where u is
// prescribed), or u = w (t: load sigma0 n on the boundary, written as the volume integral
// int grad v : sigma0). Rigid modes under t are removed by a minimal pin (one node fully fixed
// and, in elasticity, the fewest extra components that stop rotation): the load is
// self-equilibrated, so the pin carries no force and sigma, eps are unchanged. CG + AMG gets the
// rigid-body modes (translations and rotations) as its near-null space.
#include "periscale/homogenization/microstructure.h"

#include "periscale/core/names.h"

#include <mpi.h>

#include <memory>
#include <string>
#include <vector>

namespace periscale::homogenization {

enum class Physics { scalar, elasticity }; // elasticity: plane strain in 2D
enum class BoundaryCondition { d, t, dt };
enum class LinearSolver { automatic, direct, cg_amg };
inline constexpr NameTable<Physics, 2> physics_names{
    {{{Physics::scalar, "scalar"}, {Physics::elasticity, "elasticity"}}}};
inline constexpr NameTable<BoundaryCondition, 3> boundary_condition_names{
    {{{BoundaryCondition::d, "d"}, {BoundaryCondition::t, "t"}, {BoundaryCondition::dt, "dt"}}}};
inline constexpr NameTable<LinearSolver, 3> linear_solver_names{
    {{{LinearSolver::automatic, "automatic"},
      {LinearSolver::direct, "direct"},
      {LinearSolver::cg_amg, "cg_amg"}}}};
inline std::string to_string(Physics p) {
  return physics_names.name(p);
}
inline std::string to_string(BoundaryCondition b) {
  return boundary_condition_names.name(b);
}
inline std::string to_string(LinearSolver s) {
  return linear_solver_names.name(s);
}
inline Physics physics_from_string(const std::string& s) {
  return physics_names.parse(s, "physics");
}
inline BoundaryCondition boundary_condition_from_string(const std::string& s) {
  return boundary_condition_names.parse(s, "boundary_conditions");
}

int voigt_size(Physics p, int dim);

// Local stiffness (Voigt) of a pixel: phase constants, rotated for cubic grains.
std::vector<double> local_stiffness(const Microstructure& m, std::size_t pixel, Physics p);

struct WindowOptions {
  Physics physics = Physics::scalar;
  int elements_per_pixel = 1; // mesh refinement (convergence studies)
  LinearSolver solver = LinearSolver::automatic;
  std::size_t direct_max_dofs = 60000; // automatic: UMFPACK below, CG + AMG above
  double relative_tolerance = 1e-10;   // CG
  bool concurrent_bcs = true;          // solve the BC types of a large window in parallel threads
  bool amg_rotations = true; // elasticity: AMG near-null space with rotations (else translations)
  bool floating_traction = false; // elastic t with CG: rigid modes projected, no pin
};

struct ApparentTensor {
  BoundaryCondition bc = BoundaryCondition::d;
  int nv = 0;
  std::vector<double> C, S;         // nv x nv row-major: apparent stiffness and compliance
  double asymmetry = 0.;            // max |M_ij - M_ji| / max |M_ii| of M = <sigma><eps>^-1
  std::vector<double> mean_stress;  // nv x nv: column k = <sigma> of load case k
  std::vector<double> mean_strain;  // nv x nv: column k = <eps> of load case k
  std::vector<double> energy;       // <sigma . eps> per load case
  std::vector<double> hill_mandel;  // <sigma . eps> - <sigma> . <eps> per load case
  std::vector<unsigned> iterations; // CG iterations per load case (0: direct)
  double seconds = 0.;
};

struct WindowResult {
  std::vector<ApparentTensor> tensors; // one per requested BC, in order
  double density = 0.;                 // exact window average
  std::size_t dofs = 0, cells = 0;
  double seconds = 0.;
  const ApparentTensor& get(BoundaryCondition bc) const;
};

// deal.II's serial objects and Trilinos call MPI (on MPI_COMM_SELF) internally, so windows may
// be solved from several threads only when MPI runs with MPI_THREAD_MULTIPLE (or not at all).
bool mpi_allows_threads();

WindowResult solve_window(const Microstructure& m, const WindowOptions& o,
                          const std::vector<BoundaryCondition>& bcs);

// Many windows of one shape (dim, pixels per axis) and options, e.g. the bound-field windows of
// a realization: the mesh, DoF numbering, sparsity pattern, quadrature data and boundary
// constraints are built once; per window only the materials (element matrices per distinct
// phase/grain), the matrix values and the right-hand sides change. The results are those of
// solve_window, bit for bit. One object per thread (not thread-safe); serial windows only.
class WindowFamily {
public:
  WindowFamily(const Microstructure& shape, const WindowOptions& o);
  ~WindowFamily();
  WindowFamily(WindowFamily&&) noexcept;
  WindowFamily(const WindowFamily&) = delete;
  WindowFamily& operator=(const WindowFamily&) = delete;
  // m must have the shape given to the constructor (std::logic_error otherwise)
  WindowResult solve(const Microstructure& m, const std::vector<BoundaryCondition>& bcs);

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One window solved by all ranks of comm together (collective: every rank passes the same
// microstructure and options and gets the same result): parallel::distributed::Triangulation
// (p4est) partitions the mesh, Trilinos assembles and solves with CG + AMG (rigid-body near-null
// space). For windows too large for one node's memory or time; results match solve_window to
// the CG tolerance.
WindowResult solve_window_distributed(const Microstructure& m, const WindowOptions& o,
                                      const std::vector<BoundaryCondition>& bcs, MPI_Comm comm);

} // namespace periscale::homogenization

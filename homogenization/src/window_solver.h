// The window solver (deal.II, step-8 style elasticity, step-3 style scalar), specialised to
// pixel-aligned Q1 meshes: every cell has the same shape, so the strain-displacement matrices B
// at the quadrature points are computed once, and each cell's stiffness is a table lookup by
// material (phase, grain). Its parts live in window_mesh.cc (mesh, materials, constraints),
// window_loads.cc (load vectors, averages, the apparent tensor) and window_linear_solve.cc
// (direct, dense, CG + AMG, distributed). Instantiated for dim = 2, 3.
#pragma once

#include "periscale/homogenization/apparent.h"

#include <deal.II/base/tensor.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/full_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>

#include <mpi.h>

#include <array>
#include <map>
#include <memory>
#include <utility>
#include <vector>

namespace periscale::homogenization::detail {

// Voigt index -> tensor index pair (engineering shear): 2D (11, 22, 12); 3D (11, 22, 33, 23, 13,
// 12)
inline std::pair<int, int> voigt_pair(int v, int dim) {
  static const int p2[3][2] = {{0, 0}, {1, 1}, {0, 1}};
  static const int p3[6][2] = {{0, 0}, {1, 1}, {2, 2}, {1, 2}, {0, 2}, {0, 1}};
  return dim == 2 ? std::pair{p2[v][0], p2[v][1]} : std::pair{p3[v][0], p3[v][1]};
}

template <int dim> class WindowSolver {
public:
  // distributed: a parallel::distributed::Triangulation over comm (p4est), Trilinos matrices and
  // vectors, CG + AMG; otherwise a serial triangulation (UMFPACK or CG + AMG).
  WindowSolver(const Microstructure& m, const WindowOptions& o, MPI_Comm comm, bool distributed);

  // The window's materials: per distinct (phase, grain) its stiffness D and element matrix
  // (the mesh, DoFs, sparsity and constraints stay: windows of one shape share them).
  void set_materials(const Microstructure& m);
  // Constraints of every load-case pattern of these BCs, built once per mesh (before any
  // concurrent solve: solve() only reads them).
  void prepare(const std::vector<BoundaryCondition>& bcs);
  // Windows with at most dense_max_free unconstrained dofs are solved by a dense Cholesky of
  // the reduced (free-dof) matrix instead of UMFPACK: for the pipeline's small 3D windows
  // (4^3 voxels: 375 dofs) the sparse factorization's overhead dominated the window time.
  void use_dense_direct(bool on) { dense_ = on; }
  std::size_t dofs() const { return dof_.n_dofs(); }
  std::size_t cells() const { return tria_->n_global_active_cells(); }
  // The apparent tensor of one BC type (all its load cases).
  ApparentTensor solve(BoundaryCondition bc);

private:
  std::array<std::size_t, 3> n_; // pixels per axis (unit pixels)
  WindowOptions o_;
  MPI_Comm comm_;
  bool distributed_;
  bool dense_ = false; // WindowFamily: small direct windows by dense Cholesky (solve_dense)
  int ncomp_, nv_;
  std::unique_ptr<dealii::Triangulation<dim>> tria_;
  dealii::FESystem<dim> fe_;
  dealii::DoFHandler<dim> dof_;
  dealii::IndexSet owned_, relevant_;
  double volume_ = 1.;
  std::vector<std::vector<double>> D_;
  std::vector<dealii::FullMatrix<double>> Ke_;
  std::vector<double> B_, JxW_;
  std::vector<std::size_t> cell_pixel_; // per active non-artificial cell (its user index)
  std::vector<int> cell_material_;      // per such cell: index into D_, Ke_
  std::map<std::pair<int, int>, dealii::AffineConstraints<double>> constraints_; // (bc, pattern)
  struct Reduced {
    std::vector<int> index; // global dof -> free index, or -1 if constrained
    int n = 0;
  };
  std::map<std::pair<int, int>, Reduced> reduced_;         // (bc, pattern)
  std::vector<dealii::types::global_dof_index> cell_dofs_; // dpc_ per cell, in cell order
  unsigned nq_ = 0, dpc_ = 0;
  dealii::SparsityPattern sparsity_;                          // serial
  std::unique_ptr<dealii::DynamicSparsityPattern> dsparsity_; // distributed: relevant rows

  // window_mesh.cc: the constructor's steps, the constraints
  void build_mesh(const Microstructure& m, const WindowOptions& o);
  void map_cells_to_pixels();
  void compute_strain_displacement(const WindowOptions& o);
  void build_sparsity();
  int pattern(BoundaryCondition bc, int k) const;
  void fix(dealii::types::boundary_id id, int comp, dealii::AffineConstraints<double>& c) const;
  void make_constraints(BoundaryCondition bc, int k, dealii::AffineConstraints<double>& c) const;

  double Bq(unsigned q, unsigned i, int v) const {
    return B_[(q * dpc_ + i) * std::size_t(nv_) + std::size_t(v)];
  }

  // window_loads.cc
  template <class VectorType>
  void assemble_rhs(BoundaryCondition bc, int k, const dealii::AffineConstraints<double>& cons,
                    VectorType& b) const;
  template <class VectorType>
  void averages(BoundaryCondition bc, int k, const VectorType& w, ApparentTensor& r) const;

  // window_linear_solve.cc
  dealii::TrilinosWrappers::PreconditionAMG::AdditionalData amg_data() const;
  int n_rigid_modes() const { return o_.physics == Physics::scalar ? 1 : (dim == 2 ? 3 : 6); }
  // Value of rigid-body mode j (translations, then rotations about the window centre: 2D
  // (-y, x); 3D about z (-y, x, 0), x (0, -z, y), y (z, 0, -x)) for component comp at offset x.
  static double rigid_mode(int j, int comp, const dealii::Tensor<1, dim>& x) {
    if (j < dim) return j == comp ? 1. : 0.;
    if (dim == 2) return comp == 0 ? -x[1] : x[0];
    const double r[3][3] = {{-x[1], x[0], 0.}, {0., -x[dim - 1], x[1]}, {x[dim - 1], 0., -x[0]}};
    return r[j - dim][comp];
  }
  // f(global dof, component, position - centre) once or more per locally owned, unconstrained dof
  template <class F>
  void for_free_owned_dofs(const dealii::AffineConstraints<double>& cons, F f) const;
  void initialize_amg(dealii::TrilinosWrappers::PreconditionAMG& amg,
                      const dealii::TrilinosWrappers::SparseMatrix& A,
                      const dealii::AffineConstraints<double>& cons) const;
  bool direct_solve() const;
  bool floating(BoundaryCondition bc) const;
  double floating_shift() const;
  template <class VectorType>
  std::vector<VectorType> orthonormal_rigid_modes(const VectorType& like) const;
  template <class VectorType>
  void solve_iterative(BoundaryCondition bc, int k, const dealii::TrilinosWrappers::SparseMatrix& A,
                       const dealii::TrilinosWrappers::PreconditionAMG& amg, double eps,
                       const std::vector<VectorType>& Q, VectorType& w, VectorType& b,
                       ApparentTensor& r) const;
  static constexpr int dense_max_free = 1500;
  void solve_dense(BoundaryCondition bc, int pat, const std::vector<int>& loads,
                   const dealii::AffineConstraints<double>& cons, ApparentTensor& r);
  void solve_serial(BoundaryCondition bc, const std::vector<int>& loads,
                    const dealii::AffineConstraints<double>& cons, ApparentTensor& r) const;
  void solve_distributed(BoundaryCondition bc, const std::vector<int>& loads,
                         const dealii::AffineConstraints<double>& cons, ApparentTensor& r) const;
};

} // namespace periscale::homogenization::detail

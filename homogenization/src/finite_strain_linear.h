// The Newton systems of the finite-strain windows (finite_strain.cc): UMFPACK, or CG
// preconditioned by ML's AMG with the rigid-body modes of the current configuration as its
// near-null space (3D windows past a few thousand DoFs, where the sparse factorization's fill
// dominated: 0.8 s a Newton step at 12^3 voxels). Thread-safe as the linear window solver is
// (window_threads.h): each solve borrows its own MPI_COMM_SELF duplicate, ML set-up and
// destruction hold ml_mutex().
#pragma once

#include <deal.II/base/point.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/vector.h>

#include <memory>
#include <vector>

namespace periscale::homogenization::detail {

struct NewtonSystem {
  bool direct = true;
  double relative_tolerance = 1e-12; // CG: on the residual norm relative to |rhs|
};

// One Newton step's tangent K, factorized (UMFPACK) or with its AMG built, for several
// right-hand sides (the bordered systems of the macroscopic unknowns). positions and
// components per DoF give the rigid modes.
template <int dim> class NewtonSolver {
public:
  NewtonSolver(const NewtonSystem& s, const dealii::SparseMatrix<double>& K,
               const std::vector<dealii::Point<dim>>& positions, const std::vector<int>& components,
               const dealii::AffineConstraints<double>& cons);
  ~NewtonSolver();
  NewtonSolver(const NewtonSolver&) = delete;
  NewtonSolver& operator=(const NewtonSolver&) = delete;
  void solve(const dealii::Vector<double>& b, dealii::Vector<double>& x);
  long cg_iterations() const { return cg_iterations_; }

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  NewtonSystem s_;
  long cg_iterations_ = 0;
};

} // namespace periscale::homogenization::detail

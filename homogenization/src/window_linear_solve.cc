// The window solver's linear solves: UMFPACK or a dense Cholesky for small serial windows, CG
// preconditioned by ML's AMG (with the rigid-body modes as its near-null space) for large and
// distributed ones, and the floating traction operator.
#include "window_solver.h"
#include "window_threads.h"

#include <deal.II/dofs/dof_tools.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/sparse_direct.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>
#include <deal.II/lac/vector.h>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Epetra_MultiVector.h>
#include <Teuchos_ParameterList.hpp>

#include <stdexcept>
#include <type_traits>

namespace periscale::homogenization::detail {

using namespace dealii;

namespace {
// A + eps (Q Q^T - I), applied to the matrix held as A + eps I (see WindowSolver::floating).
template <class VectorType> struct FloatingOperator {
  const TrilinosWrappers::SparseMatrix& A; // holds A + eps I
  double eps;
  const std::vector<VectorType>& Q;
  void vmult(VectorType& dst, const VectorType& src) const {
    A.vmult(dst, src);
    dst.add(-eps, src);
    for (const auto& q : Q) dst.add(eps * (q * src), q);
  }
};
} // namespace

template <int dim>
TrilinosWrappers::PreconditionAMG::AdditionalData WindowSolver<dim>::amg_data() const {
  TrilinosWrappers::PreconditionAMG::AdditionalData data;
  data.elliptic = true;
  data.higher_order_elements = false;
  data.smoother_sweeps = 2;
  data.aggregation_threshold = 1e-4; // 0.02 made more, smaller aggregates: 3D elastic t
                                     // 28 vs 22 CG its, 883 vs 681 MB at 32^3
  DoFTools::extract_constant_modes(dof_, ComponentMask(unsigned(ncomp_), true),
                                   data.constant_modes);
  return data;
}

template <int dim>
template <class F>
void WindowSolver<dim>::for_free_owned_dofs(const AffineConstraints<double>& cons, F f) const {
  Point<dim> centre;
  for (int a = 0; a < dim; ++a) centre[a] = 0.5 * double(n_[a]);
  std::vector<types::global_dof_index> idx(dpc_);
  for (const auto& cell : dof_.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    cell->get_dof_indices(idx);
    for (unsigned i = 0; i < dpc_; ++i) {
      if (!owned_.is_element(idx[i]) || cons.is_constrained(idx[i])) continue;
      const auto [comp, vertex] = fe_.system_to_component_index(i);
      f(idx[i], int(comp), Tensor<1, dim>(cell->vertex(vertex) - centre));
    }
  }
}

// AMG with the full near-null space: translations and, in elasticity, the infinitesimal
// rotations (3 in 2D, 6 modes in 3D). deal.II 9.4 has no rigid-body-mode extraction, so the
// modes are built from the vertex positions and handed to ML directly.
// ML 13.2 keeps the coarse-grid "QR fix" data in a file-scope global (ml_qr_fix.cpp:
// `static ML_qr_fix* QRFixStructure`), written by ML_qr_fix_Create during the set-up and
// freed by ML_qr_fix_Destroy when a hierarchy is destroyed. Two threads setting up or
// destroying ML hierarchies at once crash in ML_qr_fix_Create (about 2 runs in 70 of
// `OMP_NUM_THREADS=3 bench_homogenization 256 8 scalar 2`). Every ML set-up and every ML
// destruction in this process therefore holds ml_mutex(); the solves (V-cycles) run
// concurrently.
template <int dim>
void WindowSolver<dim>::initialize_amg(TrilinosWrappers::PreconditionAMG& amg,
                                       const TrilinosWrappers::SparseMatrix& A,
                                       const AffineConstraints<double>& cons) const {
  std::lock_guard<std::mutex> lock(ml_mutex());
  const auto data = amg_data();
  Teuchos::ParameterList list;
  std::unique_ptr<Epetra_MultiVector> translations;
  data.set_parameters(list, translations, A);
  if (o_.physics == Physics::scalar || !o_.amg_rotations) {
    amg.initialize(A, list);
    return;
  }
  const Epetra_Map& map = A.trilinos_matrix().RowMap();
  const int nmodes = n_rigid_modes();
  Epetra_MultiVector modes(map, nmodes, true);
  for_free_owned_dofs(cons, [&](types::global_dof_index g, int comp, const Tensor<1, dim>& x) {
    const int lid = map.LID(static_cast<int>(g));
    for (int j = 0; j < nmodes; ++j) modes[j][lid] = rigid_mode(j, comp, x);
  });
  list.set("null space: type", "pre-computed");
  list.set("null space: dimension", nmodes);
  list.set("null space: vectors", modes.Values());
  amg.initialize(A, list);
}

// UMFPACK (serial windows only): asked for, or automatic and small enough
template <int dim> bool WindowSolver<dim>::direct_solve() const {
  return !distributed_ && (o_.solver == LinearSolver::direct ||
                           (o_.solver == LinearSolver::automatic && dofs() <= o_.direct_max_dofs));
}
// Traction BC, optional (WindowOptions::floating_traction): no pin. The floating (singular)
// stiffness A is solved as A + eps (Q Q^T - I) applied to the matrix held as A + eps I, with Q
// an orthonormal basis of the rigid-body modes: on the complement of the modes this is A, on
// the modes eps, so the operator is SPD and its solution is the rigid-mode-free solution of
// A w = b exactly (b is self-equilibrated, Q^T b = 0); the AMG of A + eps I preconditions it.
// eps = 1e-3 x the largest element diagonal (1e-4 left the AMG coarse levels nearly
// singular). Measured at 32^3, contrast 10, with rotations in the AMG near-null space: 22 CG
// iterations floating vs 21 pinned, so the pin stays the default; with translations only the
// pin needed 77 (aggregation threshold 0.02).
template <int dim> bool WindowSolver<dim>::floating(BoundaryCondition bc) const {
  const bool direct = direct_solve();
  // scalar problems keep the pin: their one near-null mode (constants) is handled well by
  // AMG, and the shift, fixed relative to the diagonal, would exceed the lowest eigenvalue of
  // large 2D windows (512^2: 50 CG iterations floating vs 12 pinned)
  return bc == BoundaryCondition::t && !direct && o_.floating_traction &&
         o_.physics == Physics::elasticity;
}
template <int dim> double WindowSolver<dim>::floating_shift() const {
  double d = 0.;
  for (const auto& K : Ke_)
    for (unsigned i = 0; i < dpc_; ++i) d = std::max(d, K(i, i));
  if (distributed_) MPI_Allreduce(MPI_IN_PLACE, &d, 1, MPI_DOUBLE, MPI_MAX, comm_);
  return 1e-3 * d;
}

template <int dim>
template <class VectorType>
std::vector<VectorType> WindowSolver<dim>::orthonormal_rigid_modes(const VectorType& like) const {
  AffineConstraints<double> none;
  std::vector<VectorType> Q(std::size_t(n_rigid_modes()), like);
  for (auto& q : Q) q = 0.;
  for_free_owned_dofs(none, [&](types::global_dof_index g, int comp, const Tensor<1, dim>& x) {
    for (std::size_t j = 0; j < Q.size(); ++j) Q[j](g) = rigid_mode(int(j), comp, x);
  });
  for (std::size_t j = 0; j < Q.size(); ++j) { // Gram-Schmidt, twice for round-off
    if constexpr (!std::is_same_v<VectorType, Vector<double>>)
      Q[j].compress(VectorOperation::insert);
    for (int pass = 0; pass < 2; ++pass)
      for (std::size_t i = 0; i < j; ++i) Q[j].add(-(Q[i] * Q[j]), Q[i]);
    Q[j] /= Q[j].l2_norm();
  }
  return Q;
}

template <int dim>
template <class VectorType>
void WindowSolver<dim>::solve_iterative(BoundaryCondition bc, int k,
                                        const TrilinosWrappers::SparseMatrix& A,
                                        const TrilinosWrappers::PreconditionAMG& amg, double eps,
                                        const std::vector<VectorType>& Q, VectorType& w,
                                        VectorType& b, ApparentTensor& r) const {
  SolverControl ctl(20000, std::max(1e-300, o_.relative_tolerance * b.l2_norm()));
  SolverCG<VectorType> cg(ctl);
  if (floating(bc)) {
    for (const auto& q : Q) b.add(-(q * b), q); // remove round-off in the equilibrium
    cg.solve(FloatingOperator<VectorType>{A, eps, Q}, w, b, amg);
  } else
    cg.solve(A, w, b, amg);
  r.iterations[std::size_t(k)] = ctl.last_step();
}

// Reduced-system direct solve (WindowFamily): free dofs of the pattern's constraints (which
// only fix dofs to zero), the dense matrix assembled from the element matrices, Eigen's LLT
// (SPD: every pattern removes the rigid modes), all load cases of the pattern at once. The
// same linear system as solve_serial, so the tensors agree to round-off (tested to 1e-12).
template <int dim>
void WindowSolver<dim>::solve_dense(BoundaryCondition bc, int pat, const std::vector<int>& loads,
                                    const AffineConstraints<double>& cons, ApparentTensor& r) {
  const auto& red = reduced_.at({int(bc), pat}); // built by prepare()
  if (red.n > dense_max_free) {
    solve_serial(bc, loads, cons, r);
    return;
  }
  const int n = red.n;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  std::vector<int> ri(dpc_);
  std::size_t c = 0;
  for (const auto& cell : dof_.active_cell_iterators()) {
    for (unsigned i = 0; i < dpc_; ++i) ri[i] = red.index[cell_dofs_[c * dpc_ + i]];
    const auto& K = Ke_[std::size_t(cell_material_[cell->user_index()])];
    for (unsigned j = 0; j < dpc_; ++j) {
      if (ri[j] < 0) continue;
      for (unsigned i = 0; i < dpc_; ++i)
        if (ri[i] >= 0) A(ri[i], ri[j]) += K(i, j);
    }
    ++c;
  }
  Eigen::LLT<Eigen::MatrixXd> llt(A);
  if (llt.info() != Eigen::Success)
    throw std::runtime_error("window solve: reduced matrix not positive definite");
  Eigen::MatrixXd B(n, Eigen::Index(loads.size()));
  std::vector<Vector<double>> full(loads.size(), Vector<double>(dofs()));
  for (std::size_t l = 0; l < loads.size(); ++l) {
    assemble_rhs(bc, loads[l], cons, full[l]);
    for (std::size_t i = 0; i < dofs(); ++i)
      if (red.index[i] >= 0) B(red.index[i], Eigen::Index(l)) = full[l][i];
  }
  const Eigen::MatrixXd X = llt.solve(B);
  for (std::size_t l = 0; l < loads.size(); ++l) {
    Vector<double>& w = full[l];
    for (std::size_t i = 0; i < dofs(); ++i)
      w[i] = red.index[i] >= 0 ? X(red.index[i], Eigen::Index(l)) : 0.;
    cons.distribute(w);
    averages(bc, loads[l], w, r);
  }
}

template <int dim>
void WindowSolver<dim>::solve_serial(BoundaryCondition bc, const std::vector<int>& loads,
                                     const AffineConstraints<double>& cons,
                                     ApparentTensor& r) const {
  SparseMatrix<double> A(sparsity_);
  std::vector<types::global_dof_index> idx(dpc_);
  for (const auto& cell : dof_.active_cell_iterators()) {
    cell->get_dof_indices(idx);
    cons.distribute_local_to_global(Ke_[std::size_t(cell_material_[cell->user_index()])], idx, A);
  }
  const bool direct = direct_solve();
  const double eps = floating(bc) ? floating_shift() : 0.;
  for (std::size_t i = 0; eps > 0. && i < dofs(); ++i) A.add(i, i, eps);
  SparseDirectUMFPACK lu;
  const SelfCommunicator self; // outlives the Trilinos matrix and the AMG built on it
  std::unique_ptr<TrilinosWrappers::SparseMatrix> tm; // iterative solves only
  SerializedAMG amg_holder;
  auto& amg = amg_holder.amg;
  std::vector<Vector<double>> Q;
  if (direct)
    lu.initialize(A);
  else {
    const IndexSet all = complete_index_set(dofs());
    {
      std::lock_guard<std::mutex> lock(comm_self_mutex()); // see SelfCommunicator
      tm = std::make_unique<TrilinosWrappers::SparseMatrix>();
    }
    tm->reinit(all, all, A, self.get());
    A.clear(); // Trilinos holds its own copy: keep one matrix per concurrent solve
    initialize_amg(amg, *tm, cons);
    if (eps > 0.) Q = orthonormal_rigid_modes(Vector<double>(dofs()));
  }
  for (int k : loads) {
    Vector<double> b(dofs()), w(dofs());
    assemble_rhs(bc, k, cons, b);
    if (direct) {
      w = b;
      lu.solve(w);
    } else
      solve_iterative(bc, k, *tm, amg, eps, Q, w, b, r);
    cons.distribute(w);
    averages(bc, k, w, r);
  }
}

template <int dim>
void WindowSolver<dim>::solve_distributed(BoundaryCondition bc, const std::vector<int>& loads,
                                          const AffineConstraints<double>& cons,
                                          ApparentTensor& r) const {
  TrilinosWrappers::SparseMatrix A;
  A.reinit(owned_, owned_, *dsparsity_, comm_);
  std::vector<types::global_dof_index> idx(dpc_);
  for (const auto& cell : dof_.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    cell->get_dof_indices(idx);
    cons.distribute_local_to_global(Ke_[std::size_t(cell_material_[cell->user_index()])], idx, A);
  }
  A.compress(VectorOperation::add);
  const double eps = floating(bc) ? floating_shift() : 0.;
  if (eps > 0.) {
    for (const auto i : owned_) A.add(i, i, eps);
    A.compress(VectorOperation::add);
  }
  SerializedAMG amg_holder;
  auto& amg = amg_holder.amg;
  initialize_amg(amg, A, cons);
  std::vector<TrilinosWrappers::MPI::Vector> Q;
  if (eps > 0.) Q = orthonormal_rigid_modes(TrilinosWrappers::MPI::Vector(owned_, comm_));
  for (int k : loads) {
    TrilinosWrappers::MPI::Vector b(owned_, comm_), w(owned_, comm_);
    assemble_rhs(bc, k, cons, b);
    b.compress(VectorOperation::add);
    solve_iterative(bc, k, A, amg, eps, Q, w, b, r);
    cons.distribute(w);
    TrilinosWrappers::MPI::Vector ghosted(owned_, relevant_, comm_);
    ghosted = w;
    averages(bc, k, ghosted, r);
  }
}

#define PERISCALE_WINDOW_LINEAR_SOLVE(DIM)                                                         \
  template TrilinosWrappers::PreconditionAMG::AdditionalData WindowSolver<DIM>::amg_data() const;  \
  template void WindowSolver<DIM>::initialize_amg(TrilinosWrappers::PreconditionAMG&,              \
                                                  const TrilinosWrappers::SparseMatrix&,           \
                                                  const AffineConstraints<double>&) const;         \
  template bool WindowSolver<DIM>::direct_solve() const;                                           \
  template bool WindowSolver<DIM>::floating(BoundaryCondition) const;                              \
  template double WindowSolver<DIM>::floating_shift() const;                                       \
  template void WindowSolver<DIM>::solve_dense(BoundaryCondition, int, const std::vector<int>&,    \
                                               const AffineConstraints<double>&, ApparentTensor&); \
  template void WindowSolver<DIM>::solve_serial(BoundaryCondition, const std::vector<int>&,        \
                                                const AffineConstraints<double>&, ApparentTensor&) \
      const;                                                                                       \
  template void WindowSolver<DIM>::solve_distributed(BoundaryCondition, const std::vector<int>&,   \
                                                     const AffineConstraints<double>&,             \
                                                     ApparentTensor&) const;
PERISCALE_WINDOW_LINEAR_SOLVE(2)
PERISCALE_WINDOW_LINEAR_SOLVE(3)
#undef PERISCALE_WINDOW_LINEAR_SOLVE

} // namespace periscale::homogenization::detail

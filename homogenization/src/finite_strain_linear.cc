// Newton systems of the finite-strain windows (see finite_strain_linear.h).
#include "finite_strain_linear.h"

#include "window_threads.h"

#include <deal.II/base/index_set.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/sparse_direct.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>

#include <Epetra_MultiVector.h>
#include <Teuchos_ParameterList.hpp>

#include <memory>
#include <mutex>

namespace periscale::homogenization::detail {

using namespace dealii;

template <int dim> struct NewtonSolver<dim>::Impl {
  SparseDirectUMFPACK lu;
  // iterative: the communicator outlives the Trilinos matrix and the AMG built on it
  std::unique_ptr<SelfCommunicator> self;
  std::unique_ptr<TrilinosWrappers::SparseMatrix> tm;
  std::unique_ptr<SerializedAMG> amg;
};

template <int dim>
NewtonSolver<dim>::NewtonSolver(const NewtonSystem& s, const SparseMatrix<double>& K,
                                const std::vector<Point<dim>>& pos, const std::vector<int>& comp,
                                const AffineConstraints<double>& cons)
    : impl_(std::make_unique<Impl>()), s_(s) {
  if (s.direct) {
    impl_->lu.initialize(K);
    return;
  }
  const std::size_t N = K.m();
  disable_trilinos_stacked_timer(); // solves on several threads (window_threads.h)
  impl_->self = std::make_unique<SelfCommunicator>();
  {
    std::lock_guard<std::mutex> lock(comm_self_mutex()); // see SelfCommunicator
    impl_->tm = std::make_unique<TrilinosWrappers::SparseMatrix>();
  }
  const IndexSet all = complete_index_set(N);
  impl_->tm->reinit(all, all, K, impl_->self->get());
  impl_->amg = std::make_unique<SerializedAMG>();
  std::lock_guard<std::mutex> lock(ml_mutex());
  TrilinosWrappers::PreconditionAMG::AdditionalData data;
  data.elliptic = true;
  data.higher_order_elements = false;
  data.smoother_sweeps = 2;
  data.aggregation_threshold = 1e-4;
  Teuchos::ParameterList list;
  std::unique_ptr<Epetra_MultiVector> unused;
  data.set_parameters(list, unused, *impl_->tm);
  // rigid modes about the centre: translations, rotations (1 in 2D, 3 in 3D); constrained
  // DoFs carry zeros
  const int nmodes = dim == 2 ? 3 : 6;
  Point<dim> centre;
  for (const auto& p : pos) centre += p / double(pos.size());
  const Epetra_Map& map = impl_->tm->trilinos_matrix().RowMap();
  Epetra_MultiVector modes(map, nmodes, true);
  for (std::size_t g = 0; g < N; ++g) {
    if (cons.is_constrained(g)) continue;
    const int lid = map.LID(static_cast<int>(g)), c = comp[g];
    const Tensor<1, dim> r = pos[g] - centre;
    for (int j = 0; j < dim; ++j) modes[j][lid] = j == c ? 1. : 0.;
    if (dim == 2) {
      modes[2][lid] = c == 0 ? -r[1] : r[0];
    } else {
      const double rot[3][3] = {
          {-r[1], r[0], 0.}, {0., -r[dim - 1], r[1]}, {r[dim - 1], 0., -r[0]}};
      for (int j = 0; j < 3; ++j) modes[dim + j][lid] = rot[j][c];
    }
  }
  list.set("null space: type", "pre-computed");
  list.set("null space: dimension", nmodes);
  list.set("null space: vectors", modes.Values());
  impl_->amg->amg.initialize(*impl_->tm, list);
}

template <int dim> NewtonSolver<dim>::~NewtonSolver() {
  if (!impl_) return;
  impl_->amg.reset(); // before the matrix and the communicator
  impl_->tm.reset();
}

template <int dim> void NewtonSolver<dim>::solve(const Vector<double>& b, Vector<double>& x) {
  if (s_.direct) {
    x = b;
    impl_->lu.solve(x);
    return;
  }
  SolverControl ctl(20000, std::max(1e-300, s_.relative_tolerance * b.l2_norm()));
  SolverCG<Vector<double>> cg(ctl);
  x.reinit(b.size());
  cg.solve(*impl_->tm, x, b, impl_->amg->amg);
  cg_iterations_ += long(ctl.last_step());
}

template class NewtonSolver<2>;
template class NewtonSolver<3>;

} // namespace periscale::homogenization::detail

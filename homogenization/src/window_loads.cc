// The window solver's loads and averages: the load vector of each load case (the lifting of the
// imposed strain, or the imposed stress), the window averages of strain, stress and energy with
// the Hill-Mandel residual, and the apparent tensor of one BC type from its load cases.
#include "window_solver.h"

#include "periscale/homogenization/bounds.h"

#include <deal.II/lac/trilinos_vector.h>
#include <deal.II/lac/vector.h>

#include <chrono>

namespace periscale::homogenization::detail {

using namespace dealii;

template <int dim> ApparentTensor WindowSolver<dim>::solve(BoundaryCondition bc) {
  const auto t0 = std::chrono::steady_clock::now();
  ApparentTensor r;
  r.bc = bc;
  r.nv = nv_;
  r.mean_stress.assign(std::size_t(nv_ * nv_), 0.);
  r.mean_strain.assign(std::size_t(nv_ * nv_), 0.);
  r.energy.assign(std::size_t(nv_), 0.);
  r.hill_mandel.assign(std::size_t(nv_), 0.);
  r.iterations.assign(std::size_t(nv_), 0);
  // load cases grouped by their constraint pattern (one matrix set-up per pattern)
  std::map<int, std::vector<int>> groups;
  for (int k = 0; k < nv_; ++k) groups[pattern(bc, k)].push_back(k);
  for (const auto& [pat, loads] : groups) {
    const auto& cons = constraints_.at({int(bc), pat});
    if (distributed_)
      solve_distributed(bc, loads, cons, r);
    else if (dense_ && direct_solve())
      solve_dense(bc, pat, loads, cons, r);
    else
      solve_serial(bc, loads, cons, r);
  }
  // apparent tensor over the load cases (see apparent.h): d, t: M = <sigma> <eps>^-1; dt:
  // M = <sigma> eps0^-1 = <sigma> (unit eps0 per load case), whose diagonal is each load
  // case's energy <sigma . eps> by the mixed Hill-Mandel identity. C = sym(M).
  std::vector<double> M(std::size_t(nv_ * nv_), 0.);
  if (bc == BoundaryCondition::dt)
    M = r.mean_stress;
  else {
    const auto Einv = invert(r.mean_strain, nv_);
    for (int i = 0; i < nv_; ++i)
      for (int j = 0; j < nv_; ++j)
        for (int k = 0; k < nv_; ++k)
          M[std::size_t(i * nv_ + j)] +=
              r.mean_stress[std::size_t(i * nv_ + k)] * Einv[std::size_t(k * nv_ + j)];
  }
  r.C = symmetric_part(M, nv_, &r.asymmetry);
  r.S = invert(r.C, nv_);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

template <int dim>
template <class VectorType>
void WindowSolver<dim>::assemble_rhs(BoundaryCondition bc, int k,
                                     const AffineConstraints<double>& cons, VectorType& b) const {
  // d, dt: -int B^T D eps0 (lifting u = eps0 x + w); t: int B^T sigma0 (= int_dV v . sigma0 n)
  std::vector<Vector<double>> fe_rhs;
  for (const auto& D : D_) {
    Vector<double> f(dpc_);
    for (unsigned q = 0; q < nq_; ++q)
      for (unsigned i = 0; i < dpc_; ++i) {
        const double load = bc == BoundaryCondition::t ? Bq(q, i, k) : 0.;
        double s = 0.;
        if (bc != BoundaryCondition::t)
          for (int a = 0; a < nv_; ++a) s -= Bq(q, i, a) * D[std::size_t(a * nv_ + k)];
        f[i] += (s + load) * JxW_[q];
      }
    fe_rhs.push_back(f);
  }
  std::vector<types::global_dof_index> idx(dpc_);
  for (const auto& cell : dof_.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    cell->get_dof_indices(idx);
    cons.distribute_local_to_global(fe_rhs[std::size_t(cell_material_[cell->user_index()])], idx,
                                    b);
  }
}

template <int dim>
template <class VectorType>
void WindowSolver<dim>::averages(BoundaryCondition bc, int k, const VectorType& w,
                                 ApparentTensor& r) const {
  // se (nv), ss (nv), energy: summed over this rank's cells, then over the ranks
  std::vector<double> sums(std::size_t(2 * nv_ + 1), 0.);
  double* se = sums.data();
  double* ss = sums.data() + nv_;
  double& energy = sums[std::size_t(2 * nv_)];
  std::vector<types::global_dof_index> idx(dpc_);
  std::vector<double> eps(static_cast<std::size_t>(nv_), 0.), we(dpc_, 0.);
  for (const auto& cell : dof_.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    cell->get_dof_indices(idx);
    for (unsigned i = 0; i < dpc_; ++i) we[i] = w[idx[i]];
    const auto& D = D_[std::size_t(cell_material_[cell->user_index()])];
    for (unsigned q = 0; q < nq_; ++q) {
      for (int a = 0; a < nv_; ++a) {
        double e = bc == BoundaryCondition::t ? 0. : (a == k ? 1. : 0.);
        for (unsigned i = 0; i < dpc_; ++i) e += Bq(q, i, a) * we[i];
        eps[a] = e;
      }
      for (int a = 0; a < nv_; ++a) {
        double s = 0.;
        for (int b = 0; b < nv_; ++b) s += D[std::size_t(a * nv_ + b)] * eps[b];

        se[a] += eps[a] * JxW_[q];
        ss[a] += s * JxW_[q];
        energy += s * eps[a] * JxW_[q];
      }
    }
  }
  if (distributed_)
    MPI_Allreduce(MPI_IN_PLACE, sums.data(), int(sums.size()), MPI_DOUBLE, MPI_SUM, comm_);
  for (int a = 0; a < nv_; ++a) {
    se[a] /= volume_;
    ss[a] /= volume_;
    r.mean_strain[std::size_t(a * nv_ + k)] = se[a];
    r.mean_stress[std::size_t(a * nv_ + k)] = ss[a];
  }
  r.energy[std::size_t(k)] = energy / volume_;
  // Hill-Mandel: (1/V) int_dV (t - sigma0 n).(u - eps0 x) = <sigma.eps> - sigma0.<eps>
  // - <sigma>.eps0 + sigma0.eps0. d: <eps> = eps0 -> <sigma.eps> - <sigma>.<eps>; t: <sigma> =
  // sigma0, the same. dt (mixed identity): the product vanishes pointwise for every sigma0
  // that the natural parts allow (a free multiple of the load direction), which forces
  // <eps>_k = eps0_k and leaves <sigma.eps> - <sigma>.eps0 = <sigma.eps> - <sigma>_k.
  r.hill_mandel[std::size_t(k)] =
      energy / volume_ - (bc == BoundaryCondition::t ? se[std::size_t(k)] : ss[std::size_t(k)]);
}

template ApparentTensor WindowSolver<2>::solve(BoundaryCondition);
template ApparentTensor WindowSolver<3>::solve(BoundaryCondition);
#define PERISCALE_WINDOW_LOADS(DIM, VEC)                                                           \
  template void WindowSolver<DIM>::assemble_rhs<VEC>(                                              \
      BoundaryCondition, int, const AffineConstraints<double>&, VEC&) const;                       \
  template void WindowSolver<DIM>::averages<VEC>(BoundaryCondition, int, const VEC&,               \
                                                 ApparentTensor&) const;
PERISCALE_WINDOW_LOADS(2, Vector<double>)
PERISCALE_WINDOW_LOADS(3, Vector<double>)
PERISCALE_WINDOW_LOADS(2, TrilinosWrappers::MPI::Vector)
PERISCALE_WINDOW_LOADS(3, TrilinosWrappers::MPI::Vector)
#undef PERISCALE_WINDOW_LOADS

} // namespace periscale::homogenization::detail

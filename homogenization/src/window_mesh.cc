// The window solver's mesh: the pixel-aligned Q1 triangulation (serial or p4est), the pixel and
// material of every cell, the element matrices per material, and the constraints of each load
// case pattern.
#include "window_solver.h"

#include <deal.II/base/function.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/lac/sparsity_tools.h>
#include <deal.II/numerics/vector_tools.h>

#include <cmath>
#include <stdexcept>

namespace periscale::homogenization::detail {

using namespace dealii;

template <int dim>
WindowSolver<dim>::WindowSolver(const Microstructure& m, const WindowOptions& o, MPI_Comm comm,
                                bool distributed)
    : n_(m.n), o_(o), comm_(comm), distributed_(distributed),
      ncomp_(o.physics == Physics::scalar ? 1 : dim), nv_(voigt_size(o.physics, dim)),
      tria_(distributed ? std::make_unique<parallel::distributed::Triangulation<dim>>(comm)
                        : std::make_unique<Triangulation<dim>>()),
      fe_(FE_Q<dim>(1), unsigned(ncomp_)), dof_(*tria_) {
  build_mesh(m, o);
  map_cells_to_pixels();
  compute_strain_displacement(o);
  build_sparsity();
}

template <int dim>
void WindowSolver<dim>::build_mesh(const Microstructure& m, const WindowOptions& o) {
  std::vector<unsigned> rep(dim);
  Point<dim> lo, hi;
  for (int a = 0; a < dim; ++a) {
    rep[a] = unsigned(m.n[a] * std::size_t(o.elements_per_pixel));
    hi[a] = double(m.n[a]); // unit pixels: apparent tensors do not depend on the scale
    volume_ *= hi[a];
  }
  // p4est partitions coarse cells (trees): keep their number small by refining a coarser
  // mesh globally as long as every edge count stays divisible (the cells stay pixel-aligned)
  unsigned levels = 0;
  if (distributed_)
    for (;;) {
      bool even = true;
      for (int a = 0; a < dim; ++a) even = even && rep[a] % 2 == 0 && rep[a] > 2;
      if (!even || levels == 6) break;
      for (int a = 0; a < dim; ++a) rep[a] /= 2;
      ++levels;
    }
  GridGenerator::subdivided_hyper_rectangle(*tria_, rep, lo, hi, true); // ids 2a, 2a+1
  if (levels) tria_->refine_global(levels);
  dof_.distribute_dofs(fe_);
  owned_ = dof_.locally_owned_dofs();
  DoFTools::extract_locally_relevant_dofs(dof_, relevant_);
}

// the pixel under every cell (fixed for the mesh; materials change per window)
template <int dim> void WindowSolver<dim>::map_cells_to_pixels() {
  for (const auto& cell : tria_->active_cell_iterators()) {
    if (cell->is_artificial()) continue;
    const auto c = cell->center();
    std::array<std::size_t, 3> ix{0, 0, 0};
    for (int a = 0; a < dim; ++a) ix[a] = std::min(n_[a] - 1, std::size_t(std::floor(c[a])));
    cell->set_user_index(unsigned(cell_pixel_.size()));
    cell_pixel_.push_back((ix[0] * n_[1] + ix[1]) * n_[2] + ix[2]);
  }
  cell_material_.assign(cell_pixel_.size(), 0);
}

// B matrices at the quadrature points (identical for every cell of the uniform mesh),
// from one cell of the mesh's size: a distributed mesh's first active cell may be an
// artificial, unrefined one
template <int dim> void WindowSolver<dim>::compute_strain_displacement(const WindowOptions& o) {
  QGauss<dim> quad(2);
  FEValues<dim> fv(fe_, quad, update_gradients | update_JxW_values);
  Triangulation<dim> one_cell;
  GridGenerator::hyper_cube(one_cell, 0., 1. / double(o.elements_per_pixel));
  fv.reinit(one_cell.begin_active());
  nq_ = quad.size();
  dpc_ = fe_.n_dofs_per_cell();
  B_.assign(nq_ * dpc_ * std::size_t(nv_), 0.);
  for (unsigned q = 0; q < nq_; ++q) {
    JxW_.push_back(fv.JxW(q));
    for (unsigned i = 0; i < dpc_; ++i) {
      const int c = int(fe_.system_to_component_index(i).first);
      const Tensor<1, dim> g = fv.shape_grad_component(i, q, unsigned(c));
      for (int v = 0; v < nv_; ++v) {
        double b = 0.;
        if (o.physics == Physics::scalar)
          b = g[v];
        else {
          const auto [a, bb] = voigt_pair(v, dim);
          if (a == bb)
            b = c == a ? g[a] : 0.;
          else
            b = (c == a ? g[bb] : 0.) + (c == bb ? g[a] : 0.);
        }
        B_[(q * dpc_ + i) * std::size_t(nv_) + std::size_t(v)] = b;
      }
    }
  }
}

// our constraints only fix dofs to zero (no couplings), so the plain pattern serves all
template <int dim> void WindowSolver<dim>::build_sparsity() {
  if (distributed_) {
    dsparsity_ = std::make_unique<DynamicSparsityPattern>(relevant_); // (not copyable)
    DoFTools::make_sparsity_pattern(dof_, *dsparsity_);
    SparsityTools::distribute_sparsity_pattern(*dsparsity_, owned_, comm_, relevant_);
  } else {
    DynamicSparsityPattern dsp(dof_.n_dofs());
    DoFTools::make_sparsity_pattern(dof_, dsp);
    sparsity_.copy_from(dsp);
  }
}

template <int dim> void WindowSolver<dim>::set_materials(const Microstructure& m) {
  if (m.dim != dim || m.n != n_)
    throw std::logic_error("WindowSolver: a window of another shape than the mesh");
  D_.clear();
  Ke_.clear();
  std::map<std::pair<int, int>, int> key;
  for (std::size_t c = 0; c < cell_pixel_.size(); ++c) {
    const std::size_t px = cell_pixel_[c];
    const int ph = m.phase[px];
    const bool cubic = m.phases[std::size_t(ph)].cubic && o_.physics == Physics::elasticity;
    const std::pair<int, int> k{ph, cubic && !m.grain.empty() ? m.grain[px] : -1};
    auto it = key.find(k);
    if (it == key.end()) {
      it = key.emplace(k, int(D_.size())).first;
      D_.push_back(local_stiffness(m, px, o_.physics));
    }
    cell_material_[c] = it->second;
  }
  // element matrices per material
  for (const auto& D : D_) {
    FullMatrix<double> K(dpc_, dpc_);
    for (unsigned q = 0; q < nq_; ++q)
      for (unsigned i = 0; i < dpc_; ++i) {
        std::vector<double> DB(std::size_t(nv_), 0.); // D B_i
        for (int a = 0; a < nv_; ++a)
          for (int b = 0; b < nv_; ++b) DB[a] += D[std::size_t(a * nv_ + b)] * Bq(q, i, b);
        for (unsigned j = 0; j < dpc_; ++j) {
          double s = 0.;
          for (int a = 0; a < nv_; ++a) s += Bq(q, j, a) * DB[a];
          K(j, i) += s * JxW_[q];
        }
      }
    Ke_.push_back(K);
  }
}

template <int dim> void WindowSolver<dim>::prepare(const std::vector<BoundaryCondition>& bcs) {
  for (BoundaryCondition bc : bcs)
    for (int k = 0; k < nv_; ++k) {
      const std::pair<int, int> key{int(bc), pattern(bc, k)};
      if (constraints_.count(key)) continue;
      auto& cons = constraints_[key];
      cons.reinit(relevant_);
      make_constraints(bc, k, cons);
      cons.close();
      if (!dense_ || distributed_) continue;
      auto& red = reduced_[key]; // the free dofs of this pattern (solve_dense)
      red.index.assign(dofs(), -1);
      for (std::size_t i = 0; i < dofs(); ++i)
        if (!cons.is_constrained(i)) red.index[i] = red.n++;
    }
  if (dense_ && !distributed_ && cell_dofs_.empty()) {
    std::vector<types::global_dof_index> idx(dpc_);
    for (const auto& cell : dof_.active_cell_iterators()) {
      cell->get_dof_indices(idx);
      cell_dofs_.insert(cell_dofs_.end(), idx.begin(), idx.end());
    }
  }
}

// Constraint pattern id of load case k under bc (load cases with equal ids share a matrix).
template <int dim> int WindowSolver<dim>::pattern(BoundaryCondition bc, int k) const {
  if (bc != BoundaryCondition::dt) return 0;
  if (o_.physics == Physics::scalar) return k;
  return k < dim ? 0 : k; // all normal loads share one pattern; each shear its own
}
template <int dim>
void WindowSolver<dim>::fix(types::boundary_id id, int comp, AffineConstraints<double>& c) const {
  ComponentMask mask(unsigned(ncomp_), false);
  mask.set(unsigned(comp), true);
  VectorTools::interpolate_boundary_values(dof_, id, Functions::ZeroFunction<dim>(unsigned(ncomp_)),
                                           c, mask);
}
template <int dim>
void WindowSolver<dim>::make_constraints(BoundaryCondition bc, int k,
                                         AffineConstraints<double>& c) const {
  if (bc == BoundaryCondition::d) {
    for (int f = 0; f < 2 * dim; ++f)
      for (int comp = 0; comp < ncomp_; ++comp) fix(types::boundary_id(f), comp, c);
  } else if (bc == BoundaryCondition::t && !floating(bc)) {
    // minimal pin: origin fully; elasticity: (L,0[,0]) in y [and z], (0,L,0) in z (3D)
    std::vector<std::pair<Point<dim>, std::vector<int>>> pins;
    Point<dim> o, ex, ey;
    ex[0] = double(n_[0]);
    ey[1] = double(n_[1]);
    std::vector<int> all;
    for (int comp = 0; comp < ncomp_; ++comp) all.push_back(comp);
    pins.push_back({o, all});
    if (o_.physics == Physics::elasticity) {
      pins.push_back({ex, dim == 2 ? std::vector<int>{1} : std::vector<int>{1, 2}});
      if (dim == 3) pins.push_back({ey, {2}});
    }
    for (const auto& cell : dof_.active_cell_iterators()) {
      if (cell->is_artificial()) continue;
      for (unsigned v = 0; v < GeometryInfo<dim>::vertices_per_cell; ++v)
        for (const auto& [p, comps] : pins)
          if (cell->vertex(v).distance(p) < 1e-9)
            for (int comp : comps) {
              const auto dof = cell->vertex_dof_index(v, unsigned(comp));
              if (!c.is_constrained(dof)) c.add_line(dof);
            }
    }
  } else if (bc == BoundaryCondition::t) {
    return; // floating: rigid modes handled in the operator
  } else if (o_.physics == Physics::scalar) {
    fix(types::boundary_id(2 * k), 0, c); // faces normal to the load direction
    fix(types::boundary_id(2 * k + 1), 0, c);
  } else if (k < dim) {
    for (int a = 0; a < dim; ++a) { // normal displacement on every face, zero shear traction
      fix(types::boundary_id(2 * a), a, c);
      fix(types::boundary_id(2 * a + 1), a, c);
    }
  } else {
    const auto [a, b] = voigt_pair(k, dim);
    for (int f = 0; f < 2; ++f) {
      fix(types::boundary_id(2 * a + f), b, c); // u_b = gamma/2 x_a on faces normal to a
      fix(types::boundary_id(2 * b + f), a, c); // u_a = gamma/2 x_b on faces normal to b
      for (int cc = 0; cc < dim; ++cc)
        if (cc != a && cc != b) fix(types::boundary_id(2 * cc + f), cc, c); // u_c = 0
    }
  }
}

template class WindowSolver<2>;
template class WindowSolver<3>;

} // namespace periscale::homogenization::detail

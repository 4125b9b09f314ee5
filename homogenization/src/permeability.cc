// Apparent permeability windows (see permeability.h): Stokes-Brinkman flow on the pixel mesh,
// Taylor-Hood Q2/Q1, one UMFPACK factorization per boundary condition and dim load cases.
// All work is in pixel units with mu = 1 and a unit driving; k [m^2] = k_px * pixel_size^2.
#include "periscale/homogenization/permeability.h"

#include "periscale/homogenization/bounds.h"

#include "periscale/core/errors.h"

#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/full_matrix.h>
#include <deal.II/lac/sparse_direct.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/vector.h>

#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>

namespace periscale::homogenization {

const ApparentPermeability& PermeabilityResult::get(FlowBoundaryCondition bc) const {
  for (const auto& t : tensors)
    if (t.bc == bc) return t;
  throw std::logic_error("boundary condition not solved: " + to_string(bc));
}

namespace {

using namespace dealii;
using Clock = std::chrono::steady_clock;
// A pressure mass term -eps (p, q) in pixel units: pores narrower than a few Q2 cells leave
// pressure modes that no velocity DoF sees (an isolated pixel pore has 2 free velocity DoFs and
// 4 pressure DoFs); the term fixes them at zero. Its effect on k is of order eps p^2, below
// 1e-9 relative for the windows here (the power balance reports it).
constexpr double pressure_regularization = 1e-12;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Union-find over DoF indices (pressure connectivity of the flow cells).
struct DisjointSets {
  std::vector<types::global_dof_index> parent;
  explicit DisjointSets(std::size_t n) : parent(n) {
    std::iota(parent.begin(), parent.end(), types::global_dof_index(0));
  }
  types::global_dof_index find(types::global_dof_index x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(types::global_dof_index a, types::global_dof_index b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b); // smallest index as root: deterministic
  }
};

template <int dim> class FlowWindow {
public:
  FlowWindow(const Microstructure& m, const FlowOptions& o)
      : fe_(FE_Q<dim>(2), dim, FE_Q<dim>(1), 1), dof_(tria_) {
    const int e = o.elements_per_pixel;
    std::vector<unsigned> rep(dim);
    Point<dim> lo, hi;
    volume_ = 1.;
    for (int a = 0; a < dim; ++a) {
      rep[std::size_t(a)] = unsigned(m.n[std::size_t(a)]) * unsigned(e);
      hi[a] = double(m.n[std::size_t(a)]);
      volume_ *= hi[a];
    }
    GridGenerator::subdivided_hyper_rectangle(tria_, rep, lo, hi, true); // ids 2a, 2a+1
    dof_.distribute_dofs(fe_);
    const double px2 = m.pixel_size * m.pixel_size;
    // materials: 0 = pore fluid and no-slip solid (no Brinkman term); then one per finite kappa
    std::map<double, int> brinkman;
    std::vector<double> alpha{0.};
    for (const auto& cell : tria_.active_cell_iterators()) {
      const auto c = cell->center();
      std::array<std::size_t, 3> ix{0, 0, 0};
      for (int a = 0; a < dim; ++a)
        ix[std::size_t(a)] = std::min(m.n[std::size_t(a)] - 1, std::size_t(std::floor(c[a])));
      const std::size_t px = (ix[0] * m.n[1] + ix[1]) * m.n[2] + ix[2];
      const double kappa = o.phase_permeability[std::size_t(m.phase[px])] / px2;
      cell->set_user_index(unsigned(cell_material_.size()));
      noslip_.push_back(kappa == 0.);
      int mat = 0;
      if (std::isfinite(kappa) && kappa > 0.) {
        auto [it, fresh] = brinkman.emplace(kappa, int(alpha.size()));
        if (fresh) alpha.push_back(1. / kappa);
        mat = it->second;
      }
      if (std::isfinite(kappa)) resisting_ = true;
      cell_material_.push_back(mat);
    }
    // element matrices on one cell of the mesh's size (every cell has the same shape)
    Triangulation<dim> one;
    GridGenerator::hyper_cube(one, 0., 1. / double(e));
    DoFHandler<dim> one_dof(one);
    one_dof.distribute_dofs(fe_);
    QGauss<dim> quad(3);
    FEValues<dim> fv(fe_, quad, update_values | update_gradients | update_JxW_values);
    fv.reinit(one_dof.begin_active());
    const unsigned n = fe_.n_dofs_per_cell();
    const FEValuesExtractors::Vector vel(0);
    const FEValuesExtractors::Scalar pre(dim);
    for (double al : alpha) {
      FullMatrix<double> K(n, n), D(n, n);
      for (unsigned q = 0; q < quad.size(); ++q)
        for (unsigned i = 0; i < n; ++i)
          for (unsigned j = 0; j < n; ++j) {
            const double visc = scalar_product(fv[vel].gradient(i, q), fv[vel].gradient(j, q)) +
                                al * (fv[vel].value(i, q) * fv[vel].value(j, q));
            D(i, j) += visc * fv.JxW(q);
            K(i, j) += (visc - fv[vel].divergence(i, q) * fv[pre].value(j, q) -
                        fv[pre].value(i, q) * fv[vel].divergence(j, q) -
                        pressure_regularization * fv[pre].value(i, q) * fv[pre].value(j, q)) *
                       fv.JxW(q);
          }
      Ke_.push_back(std::move(K));
      De_.push_back(std::move(D));
    }
    for (int k = 0; k < dim; ++k) {
      force_[std::size_t(k)].reinit(n);
      for (unsigned q = 0; q < quad.size(); ++q)
        for (unsigned i = 0; i < n; ++i)
          force_[std::size_t(k)](i) += fv[vel].value(i, q)[k] * fv.JxW(q);
    }
    // <v_k> = weight_k . x / volume (the unconstrained integral of the velocity component)
    std::vector<types::global_dof_index> idx(n);
    for (int k = 0; k < dim; ++k) weight_[std::size_t(k)].reinit(dof_.n_dofs());
    component_.assign(dof_.n_dofs(), 0);
    for (const auto& cell : dof_.active_cell_iterators()) {
      cell->get_dof_indices(idx);
      for (unsigned i = 0; i < n; ++i) {
        component_[idx[i]] = int(fe_.system_to_component_index(i).first);
        for (int k = 0; k < dim; ++k) weight_[std::size_t(k)](idx[i]) += force_[std::size_t(k)](i);
      }
    }
  }

  bool resisting() const { return resisting_; }
  std::size_t dofs() const { return dof_.n_dofs(); }
  std::size_t cells() const { return tria_.n_active_cells(); }

  ApparentPermeability solve(FlowBoundaryCondition bc, double px2) {
    const auto t0 = Clock::now();
    const std::size_t N = dof_.n_dofs();
    const unsigned n = fe_.n_dofs_per_cell();
    std::vector<types::global_dof_index> idx(n);
    // periodic identities, closed: every slave points at one unconstrained master (weight 1)
    AffineConstraints<double> per;
    if (bc == FlowBoundaryCondition::periodic) {
      for (int a = 0; a < dim; ++a)
        DoFTools::make_periodicity_constraints(dof_, types::boundary_id(2 * a),
                                               types::boundary_id(2 * a + 1), unsigned(a), per);
      per.close();
    }
    std::vector<types::global_dof_index> root(N);
    for (types::global_dof_index d = 0; d < N; ++d) {
      root[d] = d;
      if (const auto* entries = per.get_constraint_entries(d);
          entries != nullptr && entries->size() == 1 && (*entries)[0].second == 1.)
        root[d] = (*entries)[0].first;
    }
    // no-slip: every velocity DoF on an impermeable cell is zero (at its periodic master);
    // pressure: DoFs that touch a flow cell, their connected components, and which of those
    // touch the open window boundary (where the do-nothing condition fixes the level)
    std::vector<bool> zero(N, false), flow_p(N, false), open_p(N, false);
    DisjointSets sets(N);
    for (const auto& cell : dof_.active_cell_iterators()) {
      cell->get_dof_indices(idx);
      const bool ns = noslip_[cell->user_index()];
      types::global_dof_index first_p = N;
      for (unsigned i = 0; i < n; ++i) {
        const auto r = root[idx[i]];
        if (component_[idx[i]] < dim) {
          if (ns) zero[r] = true;
        } else if (!ns) {
          flow_p[r] = true;
          if (first_p == N)
            first_p = r;
          else
            sets.unite(first_p, r);
        }
      }
    }
    if (bc == FlowBoundaryCondition::pressure)
      for (const auto& cell : dof_.active_cell_iterators())
        for (unsigned f = 0; f < GeometryInfo<dim>::faces_per_cell; ++f)
          if (cell->face(f)->at_boundary()) {
            std::vector<types::global_dof_index> fidx(fe_.n_dofs_per_face());
            cell->face(f)->get_dof_indices(fidx);
            for (auto d : fidx)
              if (component_[d] == dim) open_p[d] = true;
          }
    std::vector<bool> component_open(N, false), pinned(N, false);
    for (types::global_dof_index d = 0; d < N; ++d)
      if (flow_p[d] && open_p[d]) component_open[sets.find(d)] = true;
    AffineConstraints<double> base;
    for (types::global_dof_index d = 0; d < N; ++d) {
      if (per.is_constrained(d)) continue; // periodic slaves follow their master below
      const bool p = component_[d] == dim;
      if ((!p && zero[d]) || (p && !flow_p[d])) base.add_line(d);
      if (p && flow_p[d]) {
        const auto c = sets.find(d);
        if (!component_open[c] && !pinned[c]) { // the first DoF of a closed component
          pinned[c] = true;
          base.add_line(d);
        }
      }
    }
    for (types::global_dof_index d = 0; d < N; ++d)
      if (const auto* entries = per.get_constraint_entries(d); entries != nullptr) {
        base.add_line(d);
        for (const auto& [master, weight] : *entries) base.add_entry(d, master, weight);
      }
    // loads: a unit body force e_k (pressure, periodic), or U = e_k on the boundary (velocity)
    std::vector<AffineConstraints<double>> cons(static_cast<std::size_t>(dim));
    std::vector<bool> on_boundary(N, false);
    if (bc == FlowBoundaryCondition::velocity)
      for (const auto& cell : dof_.active_cell_iterators())
        for (unsigned f = 0; f < GeometryInfo<dim>::faces_per_cell; ++f)
          if (cell->face(f)->at_boundary()) {
            std::vector<types::global_dof_index> fidx(fe_.n_dofs_per_face());
            cell->face(f)->get_dof_indices(fidx);
            for (auto d : fidx) on_boundary[d] = component_[d] < dim;
          }
    for (int k = 0; k < dim; ++k) {
      auto& c = cons[std::size_t(k)];
      c.copy_from(base);
      if (bc == FlowBoundaryCondition::velocity)
        for (types::global_dof_index d = 0; d < N; ++d)
          if (on_boundary[d]) {
            c.add_line(d);
            c.set_inhomogeneity(d, component_[d] == k ? 1. : 0.);
          }
      c.close();
    }
    DynamicSparsityPattern dsp(N);
    DoFTools::make_sparsity_pattern(dof_, dsp, cons[0], false);
    SparsityPattern sp;
    sp.copy_from(dsp);
    SparseMatrix<double> A(sp);
    std::vector<Vector<double>> x(static_cast<std::size_t>(dim), Vector<double>(N));
    const bool body = bc != FlowBoundaryCondition::velocity;
    const Vector<double> none(n);
    for (const auto& cell : dof_.active_cell_iterators()) {
      cell->get_dof_indices(idx);
      const auto& K = Ke_[std::size_t(cell_material_[cell->user_index()])];
      cons[0].distribute_local_to_global(K, body ? force_[0] : none, idx, A, x[0]);
      for (int k = 1; k < dim; ++k)
        cons[std::size_t(k)].distribute_local_to_global(body ? force_[std::size_t(k)] : none, idx,
                                                        x[std::size_t(k)], K);
    }
    SparseDirectUMFPACK lu;
    lu.initialize(A);
    for (int k = 0; k < dim; ++k) {
      lu.solve(x[std::size_t(k)]);
      cons[std::size_t(k)].distribute(x[std::size_t(k)]);
    }
    // mean velocities and the dissipation bilinear form D(v_j, v_k), per volume
    std::vector<double> mean(std::size_t(dim * dim)), diss(std::size_t(dim * dim), 0.);
    for (int j = 0; j < dim; ++j)
      for (int k = 0; k < dim; ++k)
        mean[std::size_t(j * dim + k)] = (weight_[std::size_t(j)] * x[std::size_t(k)]) / volume_;
    std::vector<Vector<double>> loc(static_cast<std::size_t>(dim), Vector<double>(n)),
        Dloc(static_cast<std::size_t>(dim), Vector<double>(n));
    for (const auto& cell : dof_.active_cell_iterators()) {
      cell->get_dof_indices(idx);
      const auto& D = De_[std::size_t(cell_material_[cell->user_index()])];
      for (int k = 0; k < dim; ++k) {
        for (unsigned i = 0; i < n; ++i) loc[std::size_t(k)](i) = x[std::size_t(k)](idx[i]);
        D.vmult(Dloc[std::size_t(k)], loc[std::size_t(k)]);
      }
      for (int j = 0; j < dim; ++j)
        for (int k = 0; k < dim; ++k)
          diss[std::size_t(j * dim + k)] += loc[std::size_t(j)] * Dloc[std::size_t(k)];
    }
    for (auto& v : diss) v /= volume_;
    ApparentPermeability r;
    r.bc = bc;
    r.dim = dim;
    for (int k = 0; k < dim; ++k) r.dissipation.push_back(diss[std::size_t(k * dim + k)]);
    if (body) {
      // M_jk = <v_j> of load k: the permeability per unit gradient; power <f.v> = M_kk = D
      r.k = symmetric_part(mean, dim, &r.asymmetry);
      double dmax = 0.;
      for (int k = 0; k < dim; ++k) dmax = std::max(dmax, diss[std::size_t(k * dim + k)]);
      for (int k = 0; k < dim; ++k)
        if (dmax > 0.)
          r.balance = std::max(
              r.balance,
              std::abs(mean[std::size_t(k * dim + k)] - diss[std::size_t(k * dim + k)]) / dmax);
    } else {
      // R = D(v_j, v_k) with <v> = U = e_k; k = R^-1
      const auto R = symmetric_part(diss, dim, &r.asymmetry);
      r.k = invert(R, dim);
      for (int j = 0; j < dim; ++j)
        for (int k = 0; k < dim; ++k)
          r.balance =
              std::max(r.balance, std::abs(mean[std::size_t(j * dim + k)] - (j == k ? 1. : 0.)));
    }
    for (auto& v : r.k) v *= px2;
    r.seconds = since(t0);
    return r;
  }

private:
  Triangulation<dim> tria_;
  FESystem<dim> fe_;
  DoFHandler<dim> dof_;
  double volume_ = 1.;
  bool resisting_ = false;
  std::vector<int> cell_material_; // per cell (user index): index into Ke_, De_
  std::vector<bool> noslip_;       // per cell: impermeable
  std::vector<FullMatrix<double>> Ke_, De_;
  std::array<Vector<double>, dim> force_, weight_;
  std::vector<int> component_; // per DoF: 0..dim-1 velocity, dim pressure
};

template <int dim>
PermeabilityResult solve_dim(const Microstructure& m, const FlowOptions& o,
                             const std::vector<FlowBoundaryCondition>& bcs) {
  const auto t0 = Clock::now();
  PermeabilityResult res;
  std::size_t fluid = 0;
  for (auto p : m.phase) fluid += std::isinf(o.phase_permeability[std::size_t(p)]) ? 1 : 0;
  res.porosity = double(fluid) / double(m.size());
  FlowWindow<dim> w(m, o);
  res.dofs = w.dofs();
  res.cells = w.cells();
  if (!w.resisting()) { // all pore fluid: nothing resists a uniform flow
    res.unbounded = true;
    for (auto bc : bcs) {
      ApparentPermeability a;
      a.bc = bc;
      a.dim = dim;
      a.k.assign(std::size_t(dim * dim), 0.);
      for (int k = 0; k < dim; ++k) a.k[std::size_t(k * dim + k)] = INFINITY;
      res.tensors.push_back(a);
    }
  } else {
    for (auto bc : bcs) res.tensors.push_back(w.solve(bc, m.pixel_size * m.pixel_size));
  }
  res.seconds = since(t0);
  return res;
}

} // namespace

PermeabilityResult solve_permeability_window(const Microstructure& m, const FlowOptions& o,
                                             const std::vector<FlowBoundaryCondition>& bcs) {
  m.validate();
  if (o.elements_per_pixel < 1 || o.elements_per_pixel > 16)
    throw InvalidParameter("window/elements_per_pixel", std::to_string(o.elements_per_pixel),
                           "1..16");
  if (o.phase_permeability.size() < m.phases.size())
    throw InvalidParameter("FlowOptions.phase_permeability",
                           std::to_string(o.phase_permeability.size()) + " values",
                           "one per phase (" + std::to_string(m.phases.size()) + ")");
  bool impermeable = false;
  for (std::size_t q = 0; q < m.phases.size(); ++q) {
    const double k = o.phase_permeability[q];
    if (std::isnan(k) || k < 0.)
      throw InvalidParameter("FlowOptions.phase_permeability", format_double(k),
                             ">= 0 m^2 (0: impermeable, inf: pore fluid)",
                             "phase " + std::to_string(q));
    if (k == 0. && m.volume_fraction(int(q)) > 0.) impermeable = true;
  }
  for (auto bc : bcs)
    if (bc == FlowBoundaryCondition::velocity && impermeable)
      throw InvalidParameter(
          "permeability/solid_permeability", "0", "> 0 m^2 with the velocity boundary condition",
          "a uniform boundary velocity meets the no-slip solid with a jump (unbounded "
          "dissipation); give the solid a finite (Brinkman) permeability");
  return m.dim == 2 ? solve_dim<2>(m, o, bcs) : solve_dim<3>(m, o, bcs);
}

} // namespace periscale::homogenization

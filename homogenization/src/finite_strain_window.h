// The finite-strain window (finite_strain.cc): mesh, phase laws per cell, assembly of the
// residual and the consistent tangent, the bordered Newton iteration with the macroscopic
// unknowns, and the window averages. Internal to homogenization/.
#pragma once

#include "periscale/core/errors.h"
#include "periscale/homogenization/finite_strain.h"

#include "finite_strain_linear.h"
#include "hyperelastic.h"

#include <deal.II/base/quadrature_lib.h>
#include <deal.II/base/tensor.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/full_matrix.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/vector.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace periscale::homogenization::detail {

using namespace dealii;

// a load increment that Newton, the secant or Broyden's method could not complete: the step is
// cut (see run)
struct NotConverged {
  std::string what;
};

template <int dim> class Window {
public:
  using T2 = Tensor<2, dim>;
  Window(const Microstructure& m, const FiniteStrainOptions& o)
      : fe_(FE_Q<dim>(1), dim), dof_(tria_) {
    std::vector<unsigned> rep(dim);
    Point<dim> top;
    volume_ = 1.;
    for (int a = 0; a < dim; ++a) {
      rep[std::size_t(a)] = unsigned(m.n[std::size_t(a)]);
      top[a] = double(m.n[std::size_t(a)]);
      volume_ *= top[a];
      edge_ = std::max(edge_, top[a]);
    }
    GridGenerator::subdivided_hyper_rectangle(tria_, rep, Point<dim>(), top, true);
    dof_.distribute_dofs(fe_);
    // one law per phase; the cell's user index names it
    for (const auto& ph : m.phases) mat_.push_back(Law::of(ph));
    double cells = 0.;
    for (const auto& cell : tria_.active_cell_iterators()) {
      const auto c = cell->center();
      std::array<std::size_t, 3> ijk{0, 0, 0};
      for (int a = 0; a < dim; ++a)
        ijk[std::size_t(a)] = std::min(m.n[std::size_t(a)] - 1, std::size_t(c[a]));
      const auto id = std::size_t(m.phase[m.index(ijk[0], ijk[1], ijk[2])]);
      cell->set_user_index(unsigned(id));
      const Law& l = mat_[id];
      reuss_young_ += (3. * l.K + l.G) / (9. * l.K * l.G);
      cells += 1.;
    }
    reuss_young_ = cells / reuss_young_;
    const std::size_t N = dof_.n_dofs();
    X_.resize(N);
    DoFTools::map_dofs_to_support_points(MappingQ1<dim>(), dof_, X_);
    comp_.assign(N, 0);
    face_.assign(N, -1);
    std::vector<types::global_dof_index> idx(fe_.n_dofs_per_cell());
    for (const auto& cell : dof_.active_cell_iterators()) {
      cell->get_dof_indices(idx);
      for (unsigned i = 0; i < idx.size(); ++i)
        comp_[idx[i]] = int(fe_.system_to_component_index(i).first);
      for (unsigned f = 0; f < GeometryInfo<dim>::faces_per_cell; ++f)
        if (cell->face(f)->at_boundary()) {
          std::vector<types::global_dof_index> fidx(fe_.n_dofs_per_face());
          cell->face(f)->get_dof_indices(fidx);
          for (auto d : fidx)
            if (face_[d] < 0 || cell->face(f)->boundary_id() < 2)
              face_[d] = int(cell->face(f)->boundary_id()); // x faces win at corners
        }
    }
    // UMFPACK in 2D and for small 3D windows; CG + AMG past a few thousand 3D DoFs
    system_.direct = o.linear_solver == FiniteStrainOptions::LinearSolver::direct ||
                     (o.linear_solver == FiniteStrainOptions::LinearSolver::automatic &&
                      (dim == 2 || N <= o.direct_max_dofs_3d));
    system_.relative_tolerance = o.cg_relative_tolerance;
    DynamicSparsityPattern dsp(N);
    DoFTools::make_sparsity_pattern(dof_, dsp);
    sp_.copy_from(dsp);
    K_.reinit(sp_);
    u_.reinit(N);
  }

  std::size_t dofs() const { return dof_.n_dofs(); }
  bool direct() const { return system_.direct; }
  long cg_iterations() const { return cg_iterations_; }
  // 1 / <1 / E> (Young's moduli E = 9KG / (3K + G)): a lower estimate of the axial stiffness
  double reuss_young() const { return reuss_young_; }
  Vector<double>& u() { return u_; }
  const std::vector<Point<dim>>& X() const { return X_; }
  const std::vector<int>& comp() const { return comp_; }
  const std::vector<int>& face() const { return face_; }

  // residual r = f_int - Pbar : grad v with Pbar = diag(P_ext, 0); tangent into K_ (optional)
  // through `cons` (zero lines). With `lateral`: k[a] = K_full psi_a, psi_a = X_a e_a on every
  // DoF (the affine field of a unit lateral stretch; K is symmetric, so these are its rows
  // psi_a^T K) and Paa[a] = int P_aa dV = psi_a^T f_int. Returns false if some J <= 0.
  bool assemble(const Vector<double>& u, double P_ext, Vector<double>& r,
                const AffineConstraints<double>* cons, bool tangent,
                const std::vector<int>* lateral = nullptr, std::vector<Vector<double>>* k = nullptr,
                std::vector<double>* Paa = nullptr) {
    QGauss<dim> quad(2);
    FEValues<dim> fv(fe_, quad, update_gradients | update_JxW_values);
    const FEValuesExtractors::Vector disp(0);
    const unsigned n = fe_.n_dofs_per_cell();
    const std::size_t nl = lateral ? lateral->size() : 0;
    FullMatrix<double> ck(n, n);
    Vector<double> cr(n);
    std::vector<Vector<double>> cks(nl, Vector<double>(n));
    std::vector<types::global_dof_index> idx(n);
    std::vector<T2> grad(quad.size()), gphi(n), dphi(n), Eaa(nl);
    for (std::size_t l = 0; l < nl; ++l) Eaa[l][(*lateral)[l]][(*lateral)[l]] = 1.;
    if (tangent) K_ = 0.;
    r.reinit(u.size());
    for (std::size_t l = 0; l < nl; ++l) {
      (*k)[l].reinit(u.size());
      (*Paa)[l] = 0.;
    }
    for (const auto& cell : dof_.active_cell_iterators()) {
      fv.reinit(cell);
      fv[disp].get_function_gradients(u, grad);
      const Law& mat = mat_[cell->user_index()];
      ck = 0.;
      cr = 0.;
      for (auto& v : cks) v = 0.;
      for (unsigned q = 0; q < quad.size(); ++q) {
        T2 F = grad[q];
        for (int a = 0; a < dim; ++a) F[a][a] += 1.;
        if (!(determinant(F) > 0.)) return false;
        const PointLaw<dim> s(F, mat);
        const T2 P = s.P();
        for (unsigned i = 0; i < n; ++i) gphi[i] = fv[disp].gradient(i, q);
        for (unsigned i = 0; i < n; ++i) {
          cr(i) += (scalar_product(P, gphi[i]) - P_ext * gphi[i][0][0]) * fv.JxW(q);
          if (tangent) dphi[i] = s.tangent(gphi[i]);
        }
        if (tangent)
          for (unsigned i = 0; i < n; ++i)
            for (unsigned j = 0; j < n; ++j)
              ck(i, j) += scalar_product(gphi[i], dphi[j]) * fv.JxW(q);
        for (std::size_t l = 0; l < nl; ++l) {
          const T2 AE = s.tangent(Eaa[l]); // A : E_aa; gphi_j : A : E_aa = E_aa : A : gphi_j
          for (unsigned j = 0; j < n; ++j) cks[l](j) += scalar_product(gphi[j], AE) * fv.JxW(q);
          (*Paa)[l] += P[(*lateral)[l]][(*lateral)[l]] * fv.JxW(q);
        }
      }
      cell->get_dof_indices(idx);
      for (std::size_t l = 0; l < nl; ++l)
        for (unsigned i = 0; i < n; ++i) (*k)[l](idx[i]) += cks[l](i);
      if (tangent && cons != nullptr) {
        cons->distribute_local_to_global(ck, cr, idx, K_, r);
      } else {
        for (unsigned i = 0; i < n; ++i) r(idx[i]) += cr(i);
        if (tangent)
          for (unsigned i = 0; i < n; ++i)
            for (unsigned j = 0; j < n; ++j) K_.add(idx[i], idx[j], ck(i, j));
      }
    }
    return true;
  }

  // The macroscopic unknowns solved with the displacements (bordered Newton):
  //   dead load (t): P with <F>_11 = lambda;
  //   lateral (d): the stretches lat[l] along axes[l] (the boundary data (Fbar - I) X follow
  //   them) with <P>_aa = 0.
  struct Macro {
    bool dead_load = false;
    double P = 0., lambda = 1.;
    std::vector<int> axes;
    std::vector<double> lat;
  };

  // int dphi_i,x / dX_1 dV per DoF: the load of a unit dead-load P_11, and V x the gradient of
  // <F>_11 in u
  const Vector<double>& axial_load() {
    if (axial_.size() == u_.size()) return axial_;
    axial_.reinit(u_.size());
    QGauss<dim> quad(2);
    FEValues<dim> fv(fe_, quad, update_gradients | update_JxW_values);
    const FEValuesExtractors::Vector disp(0);
    std::vector<types::global_dof_index> idx(fe_.n_dofs_per_cell());
    for (const auto& cell : dof_.active_cell_iterators()) {
      fv.reinit(cell);
      cell->get_dof_indices(idx);
      for (unsigned q = 0; q < quad.size(); ++q)
        for (unsigned i = 0; i < idx.size(); ++i)
          axial_(idx[i]) += fv[disp].gradient(i, q)[0][0] * fv.JxW(q);
    }
    return axial_;
  }

  // Newton from u_ (the predictor) for u_ and the macroscopic unknowns; returns iterations
  int newton(const AffineConstraints<double>& cons, Macro& mac, const FiniteStrainOptions& o,
             const std::string& where) {
    const std::size_t N = u_.size(), nl = mac.axes.size();
    Vector<double> r, x1(N), du(N), trial(N), rr;
    std::vector<Vector<double>> k(nl), x2(nl, Vector<double>(N)), psi(nl, Vector<double>(N));
    std::vector<double> Paa(nl), dlat(nl);
    for (std::size_t l = 0; l < nl; ++l)
      for (std::size_t d = 0; d < N; ++d)
        if (comp_[d] == mac.axes[l]) psi[l](d) = X_[d][mac.axes[l]];
    Vector<double> b, bc, xP(N);
    if (mac.dead_load) {
      b = axial_load();
      bc = b;
      cons.set_zero(bc);
    }
    for (int it = 1; it <= o.max_newton_iterations; ++it) {
      if (!assemble(u_, mac.dead_load ? mac.P : 0., r, &cons, true, nl ? &mac.axes : nullptr,
                    nl ? &k : nullptr, nl ? &Paa : nullptr))
        throw NotConverged{where + ": J <= 0"};
      r *= -1.;
      NewtonSolver<dim> solver(system_, K_, X_, comp_, cons);
      solver.solve(r, x1);
      cons.distribute(x1);
      du = x1;
      double dP = 0.;
      if (mac.dead_load) {
        // K du - b dP = -r, b . du / V = lambda - <F>_11
        solver.solve(bc, xP);
        cons.distribute(xP);
        const double g = 1. + (b * u_) / volume_ - mac.lambda;
        dP = -(g + (b * x1) / volume_) / ((b * xP) / volume_);
        du.add(dP, xP);
      }
      if (nl > 0) {
        // K_ff du0 = -r_f - sum_l dlat_l (K psi_l)_f, du = du0 + sum_l dlat_l psi_l;
        // psi_m^T (f_int + K du) = 0 for every m
        for (std::size_t l = 0; l < nl; ++l) {
          Vector<double> rhs(k[l]);
          rhs *= -1.;
          cons.set_zero(rhs);
          solver.solve(rhs, x2[l]);
          cons.distribute(x2[l]);
        }
        double M[2][2] = {{0., 0.}, {0., 0.}}, f[2] = {0., 0.};
        for (std::size_t m = 0; m < nl; ++m) {
          f[m] = -(Paa[m] + k[m] * x1);
          for (std::size_t l = 0; l < nl; ++l) M[m][l] = k[m] * x2[l] + k[m] * psi[l];
        }
        if (nl == 1) {
          dlat[0] = f[0] / M[0][0];
        } else {
          const double det = M[0][0] * M[1][1] - M[0][1] * M[1][0];
          dlat[0] = (M[1][1] * f[0] - M[0][1] * f[1]) / det;
          dlat[1] = (M[0][0] * f[1] - M[1][0] * f[0]) / det;
        }
        for (std::size_t l = 0; l < nl; ++l) {
          du.add(dlat[l], x2[l]);
          du.add(dlat[l], psi[l]);
        }
      }
      cg_iterations_ += solver.cg_iterations();
      // backtracking keeps det F > 0 (the energy is infinite beyond)
      double step = 1.;
      for (int bt = 0; bt < 30; ++bt) {
        trial = u_;
        trial.add(step, du);
        if (assemble(trial, 0., rr, nullptr, false)) break;
        step *= 0.5;
      }
      u_ = trial;
      mac.P += step * dP;
      for (std::size_t l = 0; l < nl; ++l) mac.lat[l] += step * dlat[l];
      const double norm = du.linfty_norm();
      if (!std::isfinite(norm) || !std::isfinite(dP)) break;
      if (step == 1. && norm < o.newton_tolerance * edge_) return it;
    }
    throw NotConverged{where + ": Newton did not converge in " +
                       std::to_string(o.max_newton_iterations) + " iterations"};
  }

  struct Means {
    T2 P, F;
    double W = 0.;
  };
  Means means(const Vector<double>& u) const {
    QGauss<dim> quad(2);
    FEValues<dim> fv(fe_, quad, update_gradients | update_JxW_values);
    const FEValuesExtractors::Vector disp(0);
    std::vector<T2> grad(quad.size());
    Means mm;
    for (const auto& cell : dof_.active_cell_iterators()) {
      fv.reinit(cell);
      fv[disp].get_function_gradients(u, grad);
      for (unsigned q = 0; q < quad.size(); ++q) {
        T2 F = grad[q];
        for (int a = 0; a < dim; ++a) F[a][a] += 1.;
        const PointLaw<dim> s(F, mat_[cell->user_index()]);
        mm.P += s.P() * fv.JxW(q);
        mm.F += F * fv.JxW(q);
        mm.W += s.W() * fv.JxW(q);
      }
    }
    mm.P /= volume_;
    mm.F /= volume_;
    mm.W /= volume_;
    return mm;
  }
  // <P(u) : grad(u - u_prev)>
  double power(const Vector<double>& u, const Vector<double>& u_prev) const {
    QGauss<dim> quad(2);
    FEValues<dim> fv(fe_, quad, update_gradients | update_JxW_values);
    const FEValuesExtractors::Vector disp(0);
    std::vector<T2> g(quad.size()), gp(quad.size());
    double s = 0.;
    for (const auto& cell : dof_.active_cell_iterators()) {
      fv.reinit(cell);
      fv[disp].get_function_gradients(u, g);
      fv[disp].get_function_gradients(u_prev, gp);
      for (unsigned q = 0; q < quad.size(); ++q) {
        T2 F = g[q];
        for (int a = 0; a < dim; ++a) F[a][a] += 1.;
        s += scalar_product(PointLaw<dim>(F, mat_[cell->user_index()]).P(), g[q] - gp[q]) *
             fv.JxW(q);
      }
    }
    return s / volume_;
  }
  const SparseMatrix<double>& tangent_matrix() const { return K_; }

private:
  Triangulation<dim> tria_;
  FESystem<dim> fe_;
  DoFHandler<dim> dof_;
  std::vector<Law> mat_; // per phase
  std::vector<Point<dim>> X_;
  std::vector<int> comp_, face_; // per DoF: component; boundary id (-1 interior)
  SparsityPattern sp_;
  SparseMatrix<double> K_;
  Vector<double> u_;
  NewtonSystem system_;
  Vector<double> axial_;
  long cg_iterations_ = 0;
  double volume_ = 1., edge_ = 1., reuss_young_ = 0.;
};

} // namespace periscale::homogenization::detail

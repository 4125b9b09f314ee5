// Finite-elasticity windows (see finite_strain.h): total-Lagrangian Newton on a Q1 pixel mesh,
// plane strain (2D) or 3D, geometry in pixel units, stresses in Pa.
#include "periscale/homogenization/finite_strain.h"

#include "finite_strain_linear.h"
#include "hyperelastic.h"

#include "periscale/core/errors.h"
#include "periscale/randomfields/rng.h"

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
#include <deal.II/lac/sparse_direct.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/vector.h>

#include <chrono>
#include <cmath>
#include <functional>

namespace periscale::homogenization {

const StretchResponse& FiniteStrainResult::get(BoundaryCondition bc) const {
  for (const auto& r : responses)
    if (r.bc == bc) return r;
  throw std::logic_error("boundary condition not solved: " + to_string(bc));
}

namespace {

using namespace dealii;
using detail::Law;
using detail::NewtonSolver;
using detail::PointLaw;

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
      gmax_ = std::max(gmax_, l.G);
      voigt_L_ += l.L;
      voigt_L2G_ += l.L + 2. * l.G;
      reuss_young_ += (3. * l.K + l.G) / (9. * l.K * l.G);
      cells += 1.;
    }
    voigt_L_ /= cells;
    voigt_L2G_ /= cells;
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
  double gmax() const { return gmax_; }
  bool direct() const { return system_.direct; }
  long cg_iterations() const { return cg_iterations_; }
  // volume averages of L and L + 2G (the affine small-strain moduli: a first Jacobian)
  double voigt_L() const { return voigt_L_; }
  double voigt_L2G() const { return voigt_L2G_; }
  // 1 / <1 / E> (Young's moduli E = 9KG / (3K + G)): a lower estimate of the axial stiffness
  double reuss_young() const { return reuss_young_; }
  Vector<double>& u() { return u_; }
  const std::vector<Point<dim>>& X() const { return X_; }
  const std::vector<int>& comp() const { return comp_; }
  const std::vector<int>& face() const { return face_; }
  double edge() const { return edge_; }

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
  detail::NewtonSystem system_;
  Vector<double> axial_;
  long cg_iterations_ = 0;
  double volume_ = 1., edge_ = 1., gmax_ = 0., voigt_L_ = 0., voigt_L2G_ = 0., reuss_young_ = 0.;
};

template <int dim>
StretchResponse run(Window<dim>& w, BoundaryCondition bc, const FiniteStrainOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t N = w.dofs();
  const auto& X = w.X();
  const auto& comp = w.comp();
  const auto& face = w.face();
  AffineConstraints<double> cons;
  auto pin = [&](const Point<dim>& x, int c) {
    for (std::size_t d = 0; d < N; ++d)
      if (comp[d] == c && X[d].distance(x) < 1e-9) cons.add_line(d);
  };
  Point<dim> Lx, Ly, origin;
  for (const auto& p : X) {
    Lx[0] = std::max(Lx[0], p[0]);
    Ly[1] = std::max(Ly[1], p[1]);
  }
  // rigid motions: dt leaves the lateral translations and the rotation about x; t all six
  // (three in 2D), removed by pinning the fewest components
  if (bc == BoundaryCondition::d) {
    for (std::size_t d = 0; d < N; ++d)
      if (face[d] >= 0) cons.add_line(d);
  } else if (bc == BoundaryCondition::dt) {
    for (std::size_t d = 0; d < N; ++d)
      if (comp[d] == 0 && (face[d] == 0 || face[d] == 1)) cons.add_line(d);
    for (int c = 1; c < dim; ++c) pin(origin, c);
    if (dim == 3) pin(Ly, 2);
  } else {
    for (int c = 0; c < dim; ++c) pin(origin, c);
    for (int c = 1; c < dim; ++c) pin(Lx, c);
    if (dim == 3) pin(Ly, 2);
  }
  cons.close();
  auto& u = w.u();
  u = 0.;
  StretchResponse r;
  r.bc = bc;
  r.stretch.push_back(1.);
  r.nominal_stress.push_back(0.);
  r.lateral_stretch.push_back(1.);
  r.lateral_stretch_z.push_back(1.);
  r.energy.push_back(0.);
  r.hill_mandel.push_back(0.);
  r.newton_iterations.push_back(0);
  r.increments.push_back(0);
  // the macroscopic state, and its rates d/dlambda (first guesses of the next increment)
  struct State {
    double lam = 1., lam2 = 1., lam3 = 1., P = 0.;
    double rate2 = 0., rate3 = 0., rateP = 0.;
  } st;
  st.rateP = w.reuss_young(); // a low first guess: a dead load too high can run away
  // move to new macroscopic data: the affine change as the initial guess (exact on the
  // constrained DoFs)
  auto shift = [&](double new_lam, double new_lam2, double new_lam3) {
    for (std::size_t d = 0; d < N; ++d) {
      if (comp[d] == 0) u(d) += (new_lam - st.lam) * X[d][0];
      if (comp[d] == 1 && bc == BoundaryCondition::d) u(d) += (new_lam2 - st.lam2) * X[d][1];
      if (comp[d] == 2 && bc == BoundaryCondition::d) u(d) += (new_lam3 - st.lam3) * X[d][dim - 1];
    }
    st.lam = new_lam;
    if (bc == BoundaryCondition::d) {
      st.lam2 = new_lam2;
      st.lam3 = new_lam3;
    }
  };
  const double dl = (o.max_stretch - 1.) / o.load_steps;
  // one increment from st.lam to target, Newton on the displacements with the macroscopic
  // unknowns (d: the lateral stretches with <P>_22 (= <P>_33) = 0; t: the dead load with
  // <F>_11 = target); returns the iterations, leaves the means in mm and the macroscopic
  // nominal stress in Pbar
  typename Window<dim>::Means mm;
  double Pbar = 0.;
  auto increment = [&](double target, const std::string& where) {
    const double h = target - st.lam, old2 = st.lam2, old3 = st.lam3, oldP = st.P;
    typename Window<dim>::Macro mac;
    if (bc == BoundaryCondition::d) {
      const double g2 = st.lam2 + st.rate2 * h, g3 = dim == 3 ? st.lam3 + st.rate3 * h : 1.;
      shift(target, g2, g3);
      for (int a = 1; a < dim; ++a) mac.axes.push_back(a);
      mac.lat = {g2};
      if (dim == 3) mac.lat.push_back(g3);
    } else if (bc == BoundaryCondition::t) {
      mac.dead_load = true;
      mac.P = st.P + st.rateP * h;
      mac.lambda = target;
      shift(target, 0., 0.);
    } else {
      shift(target, 0., 0.);
    }
    const int its = w.newton(cons, mac, o, where);
    if (bc == BoundaryCondition::d) {
      st.lam2 = mac.lat[0];
      if (dim == 3) st.lam3 = mac.lat[1];
    }
    mm = w.means(u);
    if (bc == BoundaryCondition::t) st.P = mac.P;
    Pbar = bc == BoundaryCondition::t ? st.P : mm.P[0][0];
    st.rate2 = (st.lam2 - old2) / h;
    st.rate3 = (st.lam3 - old3) / h;
    if (bc == BoundaryCondition::t) st.rateP = (st.P - oldP) / h;
    return its;
  };
  for (int k = 1; k <= o.load_steps; ++k) {
    const std::string where = to_string(bc) + " step " + std::to_string(k);
    const double goal = 1. + k * dl;
    // increments to the goal; an increment that does not converge is restored and halved
    const double full = goal - st.lam;
    double h = full, power = 0., work = 0.;
    int its = 0, increments = 0;
    while (st.lam != goal) {
      const double target =
          std::abs(goal - st.lam) <= std::abs(h) * (1. + 1e-12) ? goal : st.lam + h;
      const Vector<double> u0 = u;
      const State s0 = st;
      try {
        its += increment(target, where);
      } catch (const NotConverged& e) {
        u = u0;
        st = s0;
        // the smallest increment allowed: the step / 2^max_step_halvings
        if (std::abs(h) * 0.5 <
            std::abs(full) * std::ldexp(1., -o.max_step_halvings) * (1. - 1e-12))
          throw InvalidParameter("finite_strain/load_steps", std::to_string(o.load_steps),
                                 "more load steps: " + e.what + " (stretch " +
                                     format_double(s0.lam) + " -> " + format_double(target) +
                                     ", the increment already the step / 2^" +
                                     std::to_string(o.max_step_halvings) + ")");
        h *= 0.5;
        continue;
      }
      power += w.power(u, u0);
      work += Pbar * (target - s0.lam);
      ++increments;
      h = std::abs(2. * h) <= std::abs(full) ? 2. * h : full; // grow back after a cut
    }
    r.stretch.push_back(goal);
    r.nominal_stress.push_back(Pbar);
    r.lateral_stretch.push_back(mm.F[1][1]);
    r.lateral_stretch_z.push_back(dim == 3 ? mm.F[dim - 1][dim - 1] : 1.);
    r.energy.push_back(mm.W);
    r.hill_mandel.push_back(std::abs(power - work) / std::abs(work));
    r.newton_iterations.push_back(its);
    r.increments.push_back(increments);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

void check(const Microstructure& m) {
  m.validate();
  for (const auto& ph : m.phases)
    if (ph.cubic)
      throw InvalidParameter("phase " + ph.name, "cubic",
                             "an isotropic hyperelastic phase (neo-Hookean or Ogden)");
}

template <int dim>
FiniteStrainResult solve(const Microstructure& m, const FiniteStrainOptions& o,
                         const std::vector<BoundaryCondition>& bcs) {
  const auto t0 = std::chrono::steady_clock::now();
  Window<dim> w(m, o);
  FiniteStrainResult res;
  res.dofs = w.dofs();
  res.direct = w.direct();
  for (auto bc : bcs) res.responses.push_back(run(w, bc, o));
  res.cg_iterations = w.cg_iterations();
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

template <int dim>
double tangent_error(const Microstructure& m, double amplitude, std::uint64_t seed) {
  Window<dim> w(m, FiniteStrainOptions{});
  randomfields::Xoshiro256pp rng(randomfields::stream_key(seed, 0x54414e47ull));
  Vector<double> u(w.dofs()), v(w.dofs());
  for (auto& x : u) x = amplitude * (2. * rng.uniform_open() - 1.);
  for (auto& x : v) x = 2. * rng.uniform_open() - 1.;
  Vector<double> r, rp, rm, Kv(w.dofs());
  if (!w.assemble(u, 0., r, nullptr, true))
    throw InvalidParameter("amplitude", format_double(amplitude), "a field with det F > 0");
  w.tangent_matrix().vmult(Kv, v);
  const double h = 1e-6;
  Vector<double> up(u), um(u);
  up.add(h, v);
  um.add(-h, v);
  w.assemble(up, 0., rp, nullptr, false);
  w.assemble(um, 0., rm, nullptr, false);
  Vector<double> fd(rp);
  fd -= rm;
  fd /= 2. * h;
  fd -= Kv;
  return fd.linfty_norm() / Kv.linfty_norm();
}

} // namespace

FiniteStrainResult solve_finite_strain_window(const Microstructure& m, const FiniteStrainOptions& o,
                                              const std::vector<BoundaryCondition>& bcs) {
  check(m);
  require_in_range("finite_strain/max_stretch", o.max_stretch, 0.5, 3., true);
  if (o.max_stretch == 1.)
    throw InvalidParameter("finite_strain/max_stretch", "1", "!= 1 (no load)");
  if (o.load_steps < 1)
    throw InvalidParameter("finite_strain/load_steps", std::to_string(o.load_steps), ">= 1");
  return m.dim == 2 ? solve<2>(m, o, bcs) : solve<3>(m, o, bcs);
}

HyperelasticPoint hyperelastic_point(const Phase& ph, const std::array<double, 9>& F) {
  ph.validate(ph.name);
  detail::T3 F3;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) F3[i][j] = F[std::size_t(3 * i + j)];
  if (!(determinant(F3) > 0.))
    throw InvalidParameter("hyperelastic_point(F)", format_double(determinant(F3)), "det F > 0");
  const Law law = Law::of(ph);
  const PointLaw<3> s(F3, law);
  HyperelasticPoint out;
  out.energy = s.W();
  const detail::T3 P = s.P();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out.nominal_stress[std::size_t(3 * i + j)] = P[i][j];
  for (int k = 0; k < 3; ++k)
    for (int l = 0; l < 3; ++l) {
      detail::T3 H;
      H[k][l] = 1.;
      const detail::T3 dP = s.tangent(H);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) out.tangent[std::size_t(27 * i + 9 * j + 3 * k + l)] = dP[i][j];
    }
  return out;
}

UniaxialState affine_uniaxial(double lambda, const std::vector<Phase>& phases,
                              const std::vector<double>& c, int dim) {
  if (phases.size() != c.size() || phases.empty())
    throw InvalidParameter("fractions", std::to_string(c.size()), "one per phase");
  if (dim != 2 && dim != 3) throw InvalidParameter("dim", std::to_string(dim), "2 or 3");
  // F = diag(lambda, l2, l2) (3D; isotropic phases keep the lateral stretches equal) or
  // diag(lambda, l2, 1) (plane strain); Newton on sum_i c_i P_22,i(l2) = 0
  auto at = [&](double l2, double& P11, double& P22, double& dP22, double& W) {
    P11 = P22 = dP22 = W = 0.;
    const std::array<double, 9> F{lambda, 0., 0., 0., l2, 0., 0., 0., dim == 3 ? l2 : 1.};
    for (std::size_t i = 0; i < phases.size(); ++i) {
      const auto s = hyperelastic_point(phases[i], F);
      P11 += c[i] * s.nominal_stress[0];
      P22 += c[i] * s.nominal_stress[4];
      // d P_22 / d l2: A_2222 (+ A_2233 in 3D)
      dP22 += c[i] * (s.tangent[27 * 1 + 9 * 1 + 3 * 1 + 1] +
                      (dim == 3 ? s.tangent[27 * 1 + 9 * 1 + 3 * 2 + 2] : 0.));
      W += c[i] * s.energy;
    }
  };
  double l2 = 1., P11, P22, dP22, W;
  for (int it = 0; it < 100; ++it) {
    at(l2, P11, P22, dP22, W);
    const double step = P22 / dP22;
    l2 -= step;
    if (std::abs(step) < 1e-15) break;
  }
  at(l2, P11, P22, dP22, W);
  return {l2, P11, W};
}

double finite_strain_tangent_error(const Microstructure& m, double amplitude, std::uint64_t seed) {
  check(m);
  return m.dim == 2 ? tangent_error<2>(m, amplitude, seed) : tangent_error<3>(m, amplitude, seed);
}

} // namespace periscale::homogenization

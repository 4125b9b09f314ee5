// Finite-elasticity windows (see finite_strain.h): total-Lagrangian Newton on a Q1 pixel mesh,
// plane strain, geometry in pixel units, stresses in Pa.
#include "periscale/homogenization/finite_strain.h"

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
constexpr int dim = 2;
using T2 = Tensor<2, dim>;

struct Material {
  double G = 1., L = 1.; // shear modulus, Lame constant [Pa]
};

// neo-Hookean: nominal stress, energy density, and the tangent's action dP = A : H
struct NeoHooke {
  T2 P, FinvT;
  double W = 0., lnJ = 0., J = 0.;
  Material m;
  NeoHooke(const T2& F, const Material& mat) : m(mat) {
    J = determinant(F);
    FinvT = transpose(invert(F));
    lnJ = std::log(J);
    P = m.G * (F - FinvT) + m.L * lnJ * FinvT;
    W = 0.5 * m.G * (scalar_product(F, F) + 1. - 3. - 2. * lnJ) + 0.5 * m.L * lnJ * lnJ;
  }
  T2 tangent(const T2& H) const {
    // A_iJkL H_kL = G H + (G - L ln J) F^-T H^T F^-T + L tr(F^-1 H) F^-T
    return m.G * H + (m.G - m.L * lnJ) * (FinvT * transpose(H) * FinvT) +
           m.L * scalar_product(FinvT, H) * FinvT;
  }
};

class Window {
public:
  explicit Window(const Microstructure& m) : fe_(FE_Q<dim>(1), dim), dof_(tria_) {
    const std::vector<unsigned> rep{unsigned(m.n[0]), unsigned(m.n[1])};
    GridGenerator::subdivided_hyper_rectangle(tria_, rep, Point<dim>(),
                                              Point<dim>(double(m.n[0]), double(m.n[1])), true);
    dof_.distribute_dofs(fe_);
    volume_ = double(m.n[0] * m.n[1]);
    edge_ = double(std::max(m.n[0], m.n[1]));
    for (const auto& cell : tria_.active_cell_iterators()) {
      const auto c = cell->center();
      const std::size_t i = std::min(m.n[0] - 1, std::size_t(c[0])),
                        j = std::min(m.n[1] - 1, std::size_t(c[1]));
      const Phase& ph = m.phases[std::size_t(m.phase[m.index(i, j)])];
      cell->set_user_index(unsigned(mat_.size()));
      mat_.push_back({ph.shear_modulus, ph.bulk_modulus - 2. * ph.shear_modulus / 3.});
      gmax_ = std::max(gmax_, ph.shear_modulus);
    }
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
    DynamicSparsityPattern dsp(N);
    DoFTools::make_sparsity_pattern(dof_, dsp);
    sp_.copy_from(dsp);
    K_.reinit(sp_);
    u_.reinit(N);
  }

  std::size_t dofs() const { return dof_.n_dofs(); }
  double gmax() const { return gmax_; }
  Vector<double>& u() { return u_; }
  const std::vector<Point<dim>>& X() const { return X_; }
  const std::vector<int>& comp() const { return comp_; }
  const std::vector<int>& face() const { return face_; }
  double edge() const { return edge_; }

  // residual r = f_int - Pbar : grad v with Pbar = diag(P_ext, 0); tangent into K_ (optional)
  // through `cons` (zero lines); returns false if some J <= 0
  bool assemble(const Vector<double>& u, double P_ext, Vector<double>& r,
                const AffineConstraints<double>* cons, bool tangent) {
    QGauss<dim> quad(2);
    FEValues<dim> fv(fe_, quad, update_gradients | update_JxW_values);
    const FEValuesExtractors::Vector disp(0);
    const unsigned n = fe_.n_dofs_per_cell();
    FullMatrix<double> ck(n, n);
    Vector<double> cr(n);
    std::vector<types::global_dof_index> idx(n);
    std::vector<T2> grad(quad.size()), gphi(n), dphi(n);
    if (tangent) K_ = 0.;
    r.reinit(u.size());
    for (const auto& cell : dof_.active_cell_iterators()) {
      fv.reinit(cell);
      fv[disp].get_function_gradients(u, grad);
      const Material& mat = mat_[cell->user_index()];
      ck = 0.;
      cr = 0.;
      for (unsigned q = 0; q < quad.size(); ++q) {
        T2 F = grad[q];
        for (int a = 0; a < dim; ++a) F[a][a] += 1.;
        if (!(determinant(F) > 0.)) return false;
        const NeoHooke s(F, mat);
        for (unsigned i = 0; i < n; ++i) gphi[i] = fv[disp].gradient(i, q);
        for (unsigned i = 0; i < n; ++i) {
          cr(i) += (scalar_product(s.P, gphi[i]) - P_ext * gphi[i][0][0]) * fv.JxW(q);
          if (tangent) dphi[i] = s.tangent(gphi[i]);
        }
        if (tangent)
          for (unsigned i = 0; i < n; ++i)
            for (unsigned j = 0; j < n; ++j)
              ck(i, j) += scalar_product(gphi[i], dphi[j]) * fv.JxW(q);
      }
      cell->get_dof_indices(idx);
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

  // Newton at fixed boundary data (the constrained values already in u_); returns iterations
  int newton(const AffineConstraints<double>& cons, double P_ext, const FiniteStrainOptions& o,
             const std::string& where) {
    Vector<double> r, du(u_.size());
    for (int it = 1; it <= o.max_newton_iterations; ++it) {
      if (!assemble(u_, P_ext, r, &cons, true))
        throw InvalidParameter("finite_strain/max_stretch", format_double(o.max_stretch),
                               "a stretch the windows can carry", where + ": J <= 0");
      r *= -1.;
      SparseDirectUMFPACK lu;
      lu.initialize(K_);
      du = r;
      lu.solve(du);
      cons.distribute(du);
      // backtracking keeps det F > 0 (the energy is infinite beyond)
      double step = 1.;
      Vector<double> trial(u_);
      for (int b = 0; b < 30; ++b) {
        trial = u_;
        trial.add(step, du);
        Vector<double> rr;
        if (assemble(trial, P_ext, rr, nullptr, false)) break;
        step *= 0.5;
      }
      u_ = trial;
      if (step == 1. && du.linfty_norm() < o.newton_tolerance * edge_) return it;
    }
    throw InvalidParameter("finite_strain/load_steps", std::to_string(o.load_steps),
                           "more steps (Newton did not converge)", where);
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
        const NeoHooke s(F, mat_[cell->user_index()]);
        mm.P += s.P * fv.JxW(q);
        mm.F += F * fv.JxW(q);
        mm.W += s.W * fv.JxW(q);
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
        s += scalar_product(NeoHooke(F, mat_[cell->user_index()]).P, g[q] - gp[q]) * fv.JxW(q);
      }
    }
    return s / volume_;
  }
  const SparseMatrix<double>& tangent_matrix() const { return K_; }

private:
  Triangulation<dim> tria_;
  FESystem<dim> fe_;
  DoFHandler<dim> dof_;
  std::vector<Material> mat_;
  std::vector<Point<dim>> X_;
  std::vector<int> comp_, face_; // per DoF: component; boundary id (-1 interior)
  SparsityPattern sp_;
  SparseMatrix<double> K_;
  Vector<double> u_;
  double volume_ = 1., edge_ = 1., gmax_ = 0.;
};

// secant root of f from x0, x1; the last evaluation is at the returned root
double secant(double x0, double x1, double tol, const std::function<double(double)>& f,
              const std::string& where) {
  double f0 = f(x0);
  if (std::abs(f0) <= tol) return x0;
  double f1 = f(x1);
  for (int it = 0; it < 40; ++it) {
    if (std::abs(f1) <= tol) return x1;
    const double x2 = x1 - f1 * (x1 - x0) / (f1 - f0);
    x0 = x1;
    f0 = f1;
    x1 = x2;
    f1 = f(x1);
  }
  throw InvalidParameter("finite_strain/load_steps", "", "more steps (secant did not converge)",
                         where);
}

StretchResponse run(Window& w, BoundaryCondition bc, const FiniteStrainOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t N = w.dofs();
  const auto& X = w.X();
  const auto& comp = w.comp();
  const auto& face = w.face();
  AffineConstraints<double> cons;
  auto pin = [&](double x, double y, int c) {
    for (std::size_t d = 0; d < N; ++d)
      if (comp[d] == c && std::abs(X[d][0] - x) < 1e-9 && std::abs(X[d][1] - y) < 1e-9)
        cons.add_line(d);
  };
  double Lx = 0.;
  for (const auto& p : X) Lx = std::max(Lx, p[0]);
  if (bc == BoundaryCondition::d) {
    for (std::size_t d = 0; d < N; ++d)
      if (face[d] >= 0) cons.add_line(d);
  } else if (bc == BoundaryCondition::dt) {
    for (std::size_t d = 0; d < N; ++d)
      if (comp[d] == 0 && (face[d] == 0 || face[d] == 1)) cons.add_line(d);
    pin(0., 0., 1);
  } else {
    pin(0., 0., 0);
    pin(0., 0., 1);
    pin(Lx, 0., 1);
  }
  cons.close();
  auto& u = w.u();
  u = 0.;
  StretchResponse r;
  r.bc = bc;
  r.stretch.push_back(1.);
  r.nominal_stress.push_back(0.);
  r.lateral_stretch.push_back(1.);
  r.energy.push_back(0.);
  r.hill_mandel.push_back(0.);
  r.newton_iterations.push_back(0);
  double lam = 1., lam2 = 1., P = 0., dlam2 = 0., dP = 0.;
  const double dl = (o.max_stretch - 1.) / o.load_steps;
  // move to new macroscopic data: the affine change as the initial guess (exact on the
  // constrained DoFs)
  auto shift = [&](double new_lam, double new_lam2) {
    for (std::size_t d = 0; d < N; ++d) {
      if (comp[d] == 0) u(d) += (new_lam - lam) * X[d][0];
      if (comp[d] == 1 && bc == BoundaryCondition::d) u(d) += (new_lam2 - lam2) * X[d][1];
    }
    lam = new_lam;
    if (bc == BoundaryCondition::d) lam2 = new_lam2;
  };
  for (int k = 1; k <= o.load_steps; ++k) {
    const std::string where = to_string(bc) + " step " + std::to_string(k);
    const Vector<double> u_prev = u;
    const double lam_prev = lam;
    const double target = 1. + k * dl;
    int its = 0;
    double Pbar = 0.;
    Window::Means mm;
    if (bc == BoundaryCondition::d) {
      // lateral stretch with <P>_22 = 0
      const double guess = lam2 + dlam2, old = lam2;
      auto f = [&](double l2) {
        shift(target, l2);
        its += w.newton(cons, 0., o, where);
        mm = w.means(u);
        return mm.P[1][1];
      };
      secant(guess, guess + 1e-3 * std::abs(dl) + 1e-6, 1e-10 * w.gmax(), f, where);
      dlam2 = lam2 - old;
      Pbar = mm.P[0][0];
    } else if (bc == BoundaryCondition::dt) {
      shift(target, 0.);
      its += w.newton(cons, 0., o, where);
      mm = w.means(u);
      Pbar = mm.P[0][0];
    } else {
      // dead load P with <F>_11 = target
      const double guess = P + (k == 1 ? w.gmax() * dl : dP), old = P;
      auto f = [&](double p) {
        its += w.newton(cons, p, o, where);
        mm = w.means(u);
        return mm.F[0][0] - target;
      };
      if (k == 1) shift(target, 0.); // a first guess of the deformation
      P = secant(guess, guess * (1. + 1e-3) + 1e-6 * w.gmax(), 1e-13, f, where);
      dP = P - old;
      lam = target;
      Pbar = P;
    }
    const double work = Pbar * (target - lam_prev);
    r.stretch.push_back(target);
    r.nominal_stress.push_back(Pbar);
    r.lateral_stretch.push_back(mm.F[1][1]);
    r.energy.push_back(mm.W);
    r.hill_mandel.push_back(std::abs(w.power(u, u_prev) - work) / std::abs(work));
    r.newton_iterations.push_back(its);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

void check(const Microstructure& m) {
  m.validate();
  if (m.dim != 2)
    throw InvalidParameter("microstructure/dim", std::to_string(m.dim),
                           "2 (plane strain; 3D finite-strain windows are not implemented)");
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
  const auto t0 = std::chrono::steady_clock::now();
  Window w(m);
  FiniteStrainResult res;
  res.dofs = w.dofs();
  for (auto bc : bcs) res.responses.push_back(run(w, bc, o));
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

UniaxialState affine_uniaxial(double lambda, const std::vector<Phase>& phases,
                              const std::vector<double>& c) {
  if (phases.size() != c.size() || phases.empty())
    throw InvalidParameter("fractions", std::to_string(c.size()), "one per phase");
  auto at = [&](double l2, double& P11, double& P22, double& dP22, double& W) {
    P11 = P22 = dP22 = W = 0.;
    const double lnJ = std::log(lambda * l2);
    for (std::size_t i = 0; i < phases.size(); ++i) {
      const double G = phases[i].shear_modulus, L = phases[i].bulk_modulus - 2. * G / 3.;
      P11 += c[i] * (G * (lambda - 1. / lambda) + L * lnJ / lambda);
      P22 += c[i] * (G * (l2 - 1. / l2) + L * lnJ / l2);
      dP22 += c[i] * (G * (1. + 1. / (l2 * l2)) + L * (1. - lnJ) / (l2 * l2));
      W +=
          c[i] * (0.5 * G * (lambda * lambda + l2 * l2 + 1. - 3. - 2. * lnJ) + 0.5 * L * lnJ * lnJ);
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
  Window w(m);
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

} // namespace periscale::homogenization

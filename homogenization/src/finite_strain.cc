// Finite-elasticity windows (see finite_strain.h): total-Lagrangian Newton on a Q1 pixel mesh,
// plane strain (2D) or 3D, geometry in pixel units, stresses in Pa.
#include "periscale/homogenization/finite_strain.h"

#include "finite_strain_window.h"

#include "periscale/core/errors.h"
#include "periscale/randomfields/rng.h"

#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/vector.h>

#include <chrono>
#include <cmath>

namespace periscale::homogenization {

const StretchResponse& FiniteStrainResult::get(BoundaryCondition bc) const {
  for (const auto& r : responses)
    if (r.bc == bc) return r;
  throw std::logic_error("boundary condition not solved: " + to_string(bc));
}

namespace {

using namespace dealii;
using detail::NotConverged;
using detail::Window;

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
            std::abs(full) * std::ldexp(1., -o.max_step_halvings) * (1. - 1e-12)) {
          const std::string why = e.what + " (stretch " + format_double(s0.lam) + " -> " +
                                  format_double(target) + ", the increment already the step / 2^" +
                                  std::to_string(o.max_step_halvings) + ")";
          if (o.stop_on_failure)
            throw InvalidParameter("finite_strain/load_steps", std::to_string(o.load_steps),
                                   "more load steps: " + why);
          r.failure = why;
          r.failed_at_stretch = s0.lam;
          break;
        }
        h *= 0.5;
        continue;
      }
      power += w.power(u, u0);
      work += Pbar * (target - s0.lam);
      ++increments;
      h = std::abs(2. * h) <= std::abs(full) ? 2. * h : full; // grow back after a cut
    }
    if (!r.failure.empty()) { // this step and the rest not reached: NaN
      for (int q = k; q <= o.load_steps; ++q) {
        r.stretch.push_back(1. + q * dl);
        for (auto* v : {&r.nominal_stress, &r.lateral_stretch, &r.lateral_stretch_z, &r.energy,
                        &r.hill_mandel})
          v->push_back(NAN);
        r.newton_iterations.push_back(q == k ? its : 0);
        r.increments.push_back(q == k ? increments : 0);
      }
      break;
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

void validate_finite_strain(const Microstructure& m, const FiniteStrainOptions& o) {
  check(m);
  require_in_range("finite_strain/max_stretch", o.max_stretch, 0.5, 3., true);
  if (o.max_stretch == 1.)
    throw InvalidParameter("finite_strain/max_stretch", "1", "!= 1 (no load)");
  if (o.load_steps < 1)
    throw InvalidParameter("finite_strain/load_steps", std::to_string(o.load_steps), ">= 1");
  if (o.max_step_halvings < 0 || o.max_step_halvings > 30)
    throw InvalidParameter("finite_strain/max_step_halvings", std::to_string(o.max_step_halvings),
                           "0..30");
  if (o.max_newton_iterations < 1)
    throw InvalidParameter("finite_strain/max_newton_iterations",
                           std::to_string(o.max_newton_iterations), ">= 1");
}

FiniteStrainResult solve_finite_strain_window(const Microstructure& m, const FiniteStrainOptions& o,
                                              const std::vector<BoundaryCondition>& bcs) {
  validate_finite_strain(m, o);
  return m.dim == 2 ? solve<2>(m, o, bcs) : solve<3>(m, o, bcs);
}

double finite_strain_tangent_error(const Microstructure& m, double amplitude, std::uint64_t seed) {
  check(m);
  return m.dim == 2 ? tangent_error<2>(m, amplitude, seed) : tangent_error<3>(m, amplitude, seed);
}

} // namespace periscale::homogenization

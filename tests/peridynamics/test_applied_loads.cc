// Applied loads (applied_loads.h), against Newton's second law and the work-energy theorem:
// a free body under a uniform body force accelerates rigidly (momentum = F t, displacement
// a t^2 / 2, work = kinetic energy, to round-off), a traction on one face puts in the momentum
// traction x face area x t, and the work of the loads closes the energy balance.
#include "periscale/core/errors.h"
#include "periscale/peridynamics/applied_loads.h"
#include "periscale/peridynamics/system.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace periscale;
using namespace periscale::peridynamics;

namespace {
SolverOptions load_options(double h) {
  SolverOptions o;
  o.spacing = h;
  o.bond_model = BondModel::elastic_brittle;
  o.contact.enabled = false;
  o.partial_volume = PartialVolume::none;
  return o;
}
BodySpec granite_box(std::array<std::size_t, 3> n, double h) {
  BodySpec b;
  b.name = "box";
  b.material = Material::westerly_granite();
  b.material.critical_stretch = 1.; // unbreakable
  b.size = {double(n[0]) * h, double(n[1]) * h, double(n[2]) * h};
  return b;
}
} // namespace

// Uniform body force b on a free box: every node has the same acceleration b / rho, bonds stay
// unstretched, so x = x0 + a t^2 / 2 exactly as velocity Verlet integrates a constant
// acceleration; momentum M a t; the work F . x equals the kinetic energy.
TEST(AppliedLoads, BodyForceAcceleratesAFreeBodyRigidly) {
  const double h = 1e-3;
  System s({granite_box({8, 4, 4}, h)}, load_options(h));
  AppliedLoad g;
  g.name = "gravity_like";
  g.region = Shape::box({-1., -1., -1.}, {2., 2., 2.});
  g.kind = LoadKind::body_force;
  g.value = {0., 0., -2.627e7}; // rho x 1e4 m/s^2
  s.add_load(g);
  s.finalize();
  const double rho = 2627., a = -2.627e7 / rho, N = 8 * 4 * 4;
  const double M = rho * h * h * h * N;
  const auto z0 = s.position(40)[2];
  for (int k = 0; k < 50; ++k) s.step();
  const double t = s.time();
  EXPECT_NEAR(s.momentum()[2], M * a * t, 1e-9 * std::abs(M * a * t)); // Newton
  EXPECT_NEAR(s.position(40)[2] - z0, 0.5 * a * t * t, 1e-9 * std::abs(0.5 * a * t * t));
  const auto E = s.energies();
  EXPECT_NEAR(E.kinetic, 0.5 * M * a * a * t * t, 1e-9 * E.kinetic);
  EXPECT_NEAR(E.boundary_work, E.kinetic, 1e-9 * E.kinetic); // work-energy theorem
  EXPECT_LT(E.elastic, 1e-12 * E.kinetic);
  EXPECT_EQ(s.load_node_counts()[0], std::size_t(N));
}

// A traction T on the +x face layer of a free bar (ramped on): the momentum put in is T x face
// area x the integral of f (Newton; internal forces cancel pair by pair; the integral taken by
// the trapezoid rule on the steps, as velocity Verlet does), and the work of the load equals
// the energy gained (kinetic + elastic) to the integrator's accuracy.
TEST(AppliedLoads, TractionPutsInItsImpulseAndItsWork) {
  const double h = 1e-3;
  System s({granite_box({20, 4, 4}, h)}, load_options(h));
  AppliedLoad t;
  t.name = "pull";
  t.region = Shape::box({0.019, -1., -1.}, {h, 2., 2.}); // the layer of nodes at x = 19.5 h
  t.kind = LoadKind::traction;
  t.value = {5e6, 0., 0.};
  t.time_function.kind = TimeFunctionKind::ramp;
  t.time_function.t0 = 0.;
  t.time_function.t1 = 1e-6;
  s.add_load(t);
  s.finalize();
  ASSERT_EQ(s.load_node_counts()[0], 16u);
  const double area = 16 * h * h;
  for (int k = 0; k < 40; ++k) s.step();
  // velocity Verlet adds dt (F(t_n) + F(t_n+1)) / 2 per step: the trapezoid rule of the
  // impulse, exact on each linear piece of the ramp, O(dt^2) off the exact integral at its kink
  double impulse = 0.;
  for (int k = 0; k < 40; ++k)
    impulse += 0.5 * s.dt() * 5e6 * area *
               (t.time_function.value(k * s.dt()) + t.time_function.value((k + 1) * s.dt()));
  EXPECT_NEAR(impulse, 5e6 * area * t.time_function.integral(s.time()), 1e-3 * impulse);
  EXPECT_NEAR(s.momentum()[0], impulse, 1e-9 * impulse);
  const auto E = s.energies();
  EXPECT_GT(E.elastic, 0.); // the bar is stretched
  EXPECT_NEAR(E.total(), E.boundary_work, 5e-3 * E.boundary_work);
}

TEST(AppliedLoads, EmptyRegionAndBadValuesAreRefused) {
  const double h = 1e-3;
  {
    System s({granite_box({4, 4, 4}, h)}, load_options(h));
    AppliedLoad l;
    l.name = "nowhere";
    l.region = Shape::box({1., 1., 1.}, {h, h, h});
    s.add_load(l);
    try {
      s.finalize();
      FAIL() << "a load on no node was accepted";
    } catch (const InvalidParameter& e) {
      EXPECT_EQ(e.parameter(), "nowhere/region");
    }
  }
  System s({granite_box({4, 4, 4}, h)}, load_options(h));
  AppliedLoad l;
  l.name = "huge";
  l.region = Shape::box({-1., -1., -1.}, {2., 2., 2.});
  l.value = {NAN, 0., 0.};
  try {
    s.add_load(l);
    FAIL() << "a NaN load was accepted";
  } catch (const InvalidParameter& e) {
    EXPECT_EQ(e.parameter(), "huge/prescribed");
  }
}

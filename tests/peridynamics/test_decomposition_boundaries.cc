// Domain decomposition of bodies that are not boxes, under boundary conditions (shape.h,
// boundary_conditions.h): part of test_decomposition (its main initialises MPI; ctest runs it on
// 1, 2 and 3 ranks).
#include "periscale/peridynamics/boundary_conditions.h"
#include "periscale/peridynamics/shape.h"
#include "periscale/peridynamics/system.h"

#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

using namespace periscale;
using namespace periscale::peridynamics;

namespace {
SolverOptions options(BondModel m) {
  SolverOptions o;
  o.spacing = 1e-3;
  o.bond_model = m;
  return o;
}
} // namespace

// A body that is not a box (a bar with a hole, a sphere hitting it) under boundary conditions
// (a ramped push on one end, a fixed support on the other): any number of ranks gives the one-
// rank state, reactions, boundary work and energies bit for bit.
TEST(Decomposition, ShapedBodiesUnderBoundaryConditionsGiveTheOneRankState) {
  auto make = [](MPI_Comm comm) {
    BodySpec bar;
    bar.name = "bar";
    bar.material = Material::westerly_granite();
    bar.shape =
        Shape::difference(Shape::box({0., 0., 0.}, {24e-3, 6e-3, 6e-3}),
                          {Shape::cylinder({12e-3, 3e-3, 3e-3}, {0., 1., 0.}, 1.6e-3, 8e-3)});
    BodySpec ball;
    ball.name = "ball";
    ball.material = Material::steel_4340();
    ball.shape = Shape::sphere({8e-3, 8.6e-3, 3e-3}, 2.5e-3);
    ball.velocity = {0., -120., 0.};
    auto s = std::make_unique<System>(std::vector<BodySpec>{bar, ball},
                                      options(BondModel::microplastic));
    PrescribedMotion push;
    push.name = "push";
    push.region = Shape::box({-1e-3, -1e-3, -1e-3}, {3e-3, 8e-3, 8e-3});
    push.body = 0;
    push.value = {20., 0., 0.};
    push.time_function.kind = TimeFunctionKind::ramp;
    push.time_function.t1 = 2e-6;
    PrescribedMotion fixed;
    fixed.name = "fixed";
    fixed.region = Shape::box({22e-3, -1e-3, -1e-3}, {3e-3, 8e-3, 8e-3});
    s->add_boundary(push);
    s->add_boundary(fixed);
    if (comm != MPI_COMM_NULL) s->distribute(comm);
    s->finalize();
    return s;
  };
  const auto one = make(MPI_COMM_NULL), many = make(MPI_COMM_WORLD);
  for (int n = 0; n < 50; ++n) {
    one->step();
    many->step();
    if (n % 10 == 9) {
      EXPECT_EQ(one->boundary_reactions(), many->boundary_reactions()) << "step " << n;
    }
  }
  EXPECT_EQ(many->state_hash(), one->state_hash());
  EXPECT_EQ(one->boundary_node_counts(), many->boundary_node_counts());
  const Energies ea = one->energies(), eb = many->energies();
  EXPECT_GT(ea.boundary_work, 0.); // the push does work
  EXPECT_EQ(ea.boundary_work, eb.boundary_work);
  EXPECT_EQ(ea.kinetic, eb.kinetic);
  EXPECT_EQ(ea.elastic, eb.elastic);
  EXPECT_EQ(ea.contact, eb.contact);
  const auto R = one->boundary_reactions();
  EXPECT_GT(R[0][0], 0.); // the push drives the bar along +x
}

// A body inside another's box (a steel sphere in a spherical cavity of a granite cube, their
// boxes overlapping) flying into the cavity's wall: any number of ranks gives the one-rank state
// bit for bit, and with no boundary condition the total momentum stays the sphere's initial one
// (conservation; contact and bonds are pairwise) to round-off.
TEST(Decomposition, BodyInsideAnothersCavityGivesTheOneRankStateAndKeepsMomentum) {
  auto make = [](MPI_Comm comm) {
    BodySpec cube;
    cube.name = "cube";
    cube.material = Material::westerly_granite();
    cube.shape = Shape::difference(Shape::box({0., 0., 0.}, {12e-3, 12e-3, 12e-3}),
                                   {Shape::sphere({6e-3, 6e-3, 6e-3}, 4e-3)});
    BodySpec ball;
    ball.name = "ball";
    ball.material = Material::steel_4340();
    ball.shape = Shape::sphere({6e-3, 6e-3, 6e-3}, 2.6e-3);
    ball.velocity = {300., 0., 0.};
    SolverOptions o = options(BondModel::elastic_brittle);
    o.contact.enabled = true;
    auto s = std::make_unique<System>(std::vector<BodySpec>{cube, ball}, o);
    if (comm != MPI_COMM_NULL) s->distribute(comm);
    s->finalize();
    return s;
  };
  const auto one = make(MPI_COMM_NULL), many = make(MPI_COMM_WORLD);
  const auto p0 = one->momentum();
  const double k0 = one->energies().kinetic;
  double peak_contact = 0.;
  ASSERT_GT(p0[0], 0.);
  for (int n = 0; n < 120; ++n) { // the gap closes after about 2 us, the sphere is back by 12
    one->step();
    many->step();
    if (n % 10 == 9) peak_contact = std::max(peak_contact, one->energies().contact);
  }
  EXPECT_EQ(many->state_hash(), one->state_hash());
  const Energies e = one->energies(), em = many->energies();
  EXPECT_GT(peak_contact, 0.03 * k0); // the sphere has hit the wall (and bounced back)
  EXPECT_EQ(e.kinetic, em.kinetic);
  const auto p = many->momentum();
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(p[a], p0[a], 1e-9 * std::abs(p0[0])) << a;
}

// The Lattice (lattice.h) on its own: bond counts of a box and of a plane cut against closed-form
// counts over the stencil, and the recomputed reference positions against the perturbed arrays.
#include "periscale/peridynamics/lattice.h"

#include "periscale/core/errors.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

using namespace periscale::peridynamics;

namespace {
BodySpec box(const std::string& name, std::array<double, 3> corner, std::array<double, 3> size) {
  BodySpec b;
  b.name = name;
  b.corner = corner;
  b.size = size;
  return b;
}
} // namespace

// A box of n0 x n1 x n2 nodes holds, for stencil offset o, prod_a (n_a - |o_a|) bonds of that
// offset (a closed-form count, independent of the lattice's own bounds test); a removed node
// takes away its bonds both ways.
TEST(Lattice, BondsOfABoxMatchTheClosedFormCount) {
  const double h = 1e-3;
  Lattice lat({box("b", {0., 0., 0.}, {9e-3, 7e-3, 8e-3})}, h, 3., PartialVolume::linear);
  const auto& b = lat.bodies()[0];
  ASSERT_EQ(b.n[0], 9u);
  ASSERT_EQ(b.n[1], 7u);
  ASSERT_EQ(b.n[2], 8u);
  const auto ref = [&](std::size_t i) { return lat.reference_position(i); };
  auto count_intact = [&] {
    std::size_t n = 0;
    for (std::size_t i = 0; i < lat.size(); ++i)
      for (std::size_t k = 0; k < lat.stencil().size(); ++k)
        n += lat.recorded_state(i, k, ref) == bond_intact;
    return n;
  };
  std::size_t expected = 0;
  for (const auto& o : lat.stencil().offset) {
    std::size_t p = 1;
    for (int a = 0; a < 3; ++a) p *= b.n[a] - std::size_t(std::abs(o[a]));
    expected += p;
  }
  EXPECT_EQ(count_intact(), expected);
  // an interior node: all its K bonds, counted from both ends, go
  const std::size_t interior = (4 * b.n[1] + 3) * b.n[2] + 4;
  lat.remove_node(interior);
  EXPECT_EQ(count_intact(), expected - 2 * lat.stencil().size());
}

// A plane between two slabs separates, for offset o, |o_x| * prod_{y,z} (n_a - |o_a|) node pairs
// (counted from both ends); the cut marks exactly those, only in its body.
TEST(Lattice, PlaneCutMarksExactlyTheBondsThatCrossIt) {
  const double h = 1e-3;
  Lattice lat({box("column", {0., 0., 0.}, {10e-3, 6e-3, 5e-3}),
               box("other", {20e-3, 0., 0.}, {10e-3, 6e-3, 5e-3})},
              h, 3., PartialVolume::none);
  SetupCut cut;
  cut.point = {5e-3, 0., 0.}; // between slabs 4 and 5 (nodes at cell centres)
  cut.normal = {1., 0., 0.};
  cut.body = 0;
  cut.mark = bond_cut;
  lat.add_cut(cut);
  const auto& b = lat.bodies()[0];
  std::size_t expected = 0;
  for (const auto& o : lat.stencil().offset)
    expected += std::size_t(std::abs(o[0])) * (b.n[1] - std::size_t(std::abs(o[1]))) *
                (b.n[2] - std::size_t(std::abs(o[2])));
  const auto ref = [&](std::size_t i) { return lat.reference_position(i); };
  std::size_t marked = 0, marked_other = 0;
  for (std::size_t i = 0; i < lat.size(); ++i)
    for (std::size_t k = 0; k < lat.stencil().size(); ++k)
      if (lat.recorded_state(i, k, ref) == bond_cut)
        (lat.body_of(i) == 0 ? marked : marked_other)++;
  EXPECT_EQ(marked, expected);
  EXPECT_EQ(marked_other, 0u);
}

// reference_position replays the recorded perturbations bit for bit (what a rank uses for a node
// it does not hold); a body-only perturbation leaves the other body on the lattice.
TEST(Lattice, ReferencePositionReplaysThePerturbationsBitForBit) {
  const double h = 0.5e-3;
  Lattice lat(
      {box("a", {0., 0., 0.}, {4e-3, 3e-3, 3e-3}), box("b", {5e-3, 0., 0.}, {3e-3, 3e-3, 3e-3})}, h,
      3., PartialVolume::linear);
  const std::size_t N = lat.size();
  std::vector<double> x(N), y(N), z(N);
  for (std::size_t i = 0; i < N; ++i) {
    const auto r = lat.lattice_position(i);
    x[i] = r[0], y[i] = r[1], z[i] = r[2];
  }
  lat.perturb(0.2 * h, 17, -1, x.data(), y.data(), z.data());
  lat.perturb(0.1 * h, 99, 1, x.data(), y.data(), z.data());
  std::size_t moved_twice = 0;
  for (std::size_t i = 0; i < N; ++i) {
    const auto r = lat.reference_position(i), l = lat.lattice_position(i);
    EXPECT_EQ(r[0], x[i]);
    EXPECT_EQ(r[1], y[i]);
    EXPECT_EQ(r[2], z[i]);
    for (int a = 0; a < 3; ++a) EXPECT_LE(std::abs(r[a] - l[a]), (0.2 + 0.1) * h);
    const double d = std::hypot(r[0] - l[0], r[1] - l[1], r[2] - l[2]);
    EXPECT_LE(d, lat.max_perturbation() + 1e-18);
    moved_twice += lat.body_of(i) == 1 && std::abs(r[0] - l[0]) > 0.2 * h;
  }
  EXPECT_GT(moved_twice, 0u); // the second perturbation did move body 1's nodes
  EXPECT_TRUE(lat.perturbed());
}

// Bodies may share a box (a sphere in another body's hole) as long as their nodes stay a
// spacing apart; the check finds the closest pair by brute force over both lattices.
TEST(Lattice, NestedBodiesAreRefusedExactlyWhenTheirNodesComeCloserThanASpacing) {
  const double h = 1e-3;
  BodySpec cube;
  cube.name = "cube";
  cube.shape = Shape::difference(Shape::box({0., 0., 0.}, {12e-3, 12e-3, 12e-3}),
                                 {Shape::sphere({6e-3, 6e-3, 6e-3}, 4e-3)});
  // the brute-force closest distance between present nodes of the two bodies
  const auto closest = [&](const std::vector<BodySpec>& specs) {
    const Lattice lat(specs, h, 3., PartialVolume::linear);
    double best = 1e300;
    for (std::size_t i = 0; i < lat.size(); ++i)
      for (std::size_t j = 0; j < lat.size(); ++j) {
        if (!lat.active(i) || !lat.active(j) || lat.body_of(i) != 0 || lat.body_of(j) != 1)
          continue;
        const auto x = lat.lattice_position(i), y = lat.lattice_position(j);
        best = std::min(best, std::hypot(x[0] - y[0], x[1] - y[1], x[2] - y[2]));
      }
    return best;
  };
  for (const double r : {2.9e-3, 2.6e-3}) { // a gap, and a wider one
    BodySpec ball;
    ball.name = "ball";
    ball.shape = Shape::sphere({6e-3, 6e-3, 6e-3}, r);
    EXPECT_FALSE(bodies_too_close({cube, ball}, h)) << r;
    EXPECT_GE(closest({cube, ball}), 0.99 * h) << r;
  }
  BodySpec big;
  big.name = "ball";
  big.shape = Shape::sphere({6.3e-3, 6e-3, 6e-3}, 3.6e-3); // off centre: touches the wall
  const auto clash = bodies_too_close({cube, big}, h);
  ASSERT_TRUE(clash);
  EXPECT_EQ(clash->body, 1u);
  EXPECT_EQ(clash->other, 0u);
  EXPECT_LT(clash->distance, 0.99 * h);
  EXPECT_THROW(Lattice({cube, big}, h, 3., PartialVolume::linear), periscale::InvalidParameter);
  // two plain boxes that overlap, and two a spacing apart (the paper's impactor and column)
  BodySpec a, b;
  a.size = {4e-3, 4e-3, 4e-3};
  b.corner = {2e-3, 0., 0.};
  b.size = {4e-3, 4e-3, 4e-3};
  EXPECT_TRUE(bodies_too_close({a, b}, h));
  b.corner = {4e-3, 0., 0.};
  EXPECT_FALSE(bodies_too_close({a, b}, h));
}

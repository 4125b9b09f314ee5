// Shapes (shape.h) and boundary conditions (boundary_conditions.h), each against something
// independent: node counts against the analytic volumes, a bar driven at one end against 1-D
// wave theory (the jump condition sigma = rho c v, doubling of the particle velocity at a free
// end), the reaction against the momentum it puts in (conservation of momentum), the
// boundary work against the energy it puts in (conservation of energy), and one rank against
// two (bit-identical).
#include "periscale/core/errors.h"
#include "periscale/peridynamics/boundary_conditions.h"
#include "periscale/peridynamics/shape.h"
#include "periscale/peridynamics/system.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <numbers>
#include <vector>

using namespace periscale;
using namespace periscale::peridynamics;

namespace {
std::size_t nodes_inside(const Shape& s, double h, const std::array<double, 3>& lo,
                         const std::array<std::size_t, 3>& n) {
  std::size_t c = 0;
  for (std::size_t i = 0; i < n[0]; ++i)
    for (std::size_t j = 0; j < n[1]; ++j)
      for (std::size_t k = 0; k < n[2]; ++k)
        c += contains(s, {lo[0] + (double(i) + 0.5) * h, lo[1] + (double(j) + 0.5) * h,
                          lo[2] + (double(k) + 0.5) * h});
  return c;
}
SolverOptions elastic_options(double h) {
  SolverOptions o;
  o.spacing = h;
  o.bond_model = BondModel::elastic_brittle;
  o.contact.enabled = false;
  o.partial_volume = PartialVolume::none;
  return o;
}
Material unbreakable_granite() {
  Material m = Material::westerly_granite();
  m.critical_stretch = 1.;
  return m;
}
} // namespace

// Lattice points in a sphere of radius 12 h and in a tilted cylinder approach their analytic
// volumes (the lattice-point error of a smooth body is O(surface h), here < 3 %).
TEST(Shape, NodeCountsMatchAnalyticVolumes) {
  const double h = 1e-3;
  const Shape sphere = Shape::sphere({0., 0., 0.}, 12e-3);
  const double vs =
      double(nodes_inside(sphere, h, {-13e-3, -13e-3, -13e-3}, {26, 26, 26})) * h * h * h;
  EXPECT_NEAR(vs / volume(sphere), 1., 0.03);
  const Shape cyl = Shape::cylinder({0., 0., 0.}, {1., 1., 0.}, 8e-3, 20e-3);
  const auto bb = bounding_box(cyl);
  const std::array<std::size_t, 3> n{std::size_t(std::ceil((bb[1][0] - bb[0][0]) / h)) + 2,
                                     std::size_t(std::ceil((bb[1][1] - bb[0][1]) / h)) + 2,
                                     std::size_t(std::ceil((bb[1][2] - bb[0][2]) / h)) + 2};
  const double vc =
      double(nodes_inside(cyl, h, {bb[0][0] - h, bb[0][1] - h, bb[0][2] - h}, n)) * h * h * h;
  EXPECT_NEAR(vc / volume(cyl), 1., 0.03);
  // its bounding box: along x and y half the axis' projection plus r sin(45 deg); along z, r
  const double half_xy = 0.5 * 20e-3 / std::sqrt(2.) + 8e-3 / std::sqrt(2.);
  EXPECT_NEAR(bb[1][0], half_xy, 1e-15);
  EXPECT_NEAR(bb[0][1], -half_xy, 1e-15);
  EXPECT_NEAR(bb[1][2], 8e-3, 1e-15);
}

// A plate with a hole and a notch (difference) holds the plate's nodes less those of the parts
// it removes (counted on their own), and a union counts its overlap once.
TEST(Shape, DifferenceAndUnionCountNodesExactly) {
  const double h = 1e-3;
  const Shape plate = Shape::box({0., 0., 0.}, {30e-3, 20e-3, 4e-3});
  const Shape hole = Shape::cylinder({15e-3, 10e-3, 2e-3}, {0., 0., 1.}, 4e-3, 4e-3);
  const Shape notch = Shape::box({0., 9.5e-3, 0.}, {6e-3, 1e-3, 4e-3});
  const Shape holed = Shape::difference(plate, {hole, notch});
  const std::array<double, 3> lo{0., 0., 0.};
  const std::array<std::size_t, 3> n{30, 20, 4};
  const std::size_t np = nodes_inside(plate, h, lo, n), nh = nodes_inside(hole, h, lo, n),
                    nn = nodes_inside(notch, h, lo, n);
  ASSERT_GT(nh, 0u);
  ASSERT_GT(nn, 0u);
  EXPECT_EQ(nodes_inside(holed, h, lo, n), np - nh - nn); // hole and notch do not meet
  const Shape both = Shape::union_of({hole, Shape::box({14e-3, 9e-3, 0.}, {10e-3, 2e-3, 4e-3})});
  std::size_t overlap = 0;
  for (std::size_t i = 0; i < n[0]; ++i)
    for (std::size_t j = 0; j < n[1]; ++j)
      for (std::size_t k = 0; k < n[2]; ++k) {
        const std::array<double, 3> x{(i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h};
        overlap += contains(hole, x) && contains(both.parts[1], x);
      }
  EXPECT_EQ(nodes_inside(both, h, lo, n), nh + nodes_inside(both.parts[1], h, lo, n) - overlap);
}

// A body of a shape keeps exactly the nodes inside it; one that holds no node, and an invalid
// shape, are refused naming the body's entry.
TEST(Shape, ShapedBodyKeepsTheNodesInsideAndBadShapesAreRefused) {
  const double h = 1e-3;
  BodySpec disc;
  disc.name = "disc";
  disc.material = unbreakable_granite();
  disc.shape = Shape::cylinder({0., 0., 0.}, {0., 0., 1.}, 10e-3, 4e-3);
  System sys({disc}, elastic_options(h));
  std::size_t active = 0;
  for (std::size_t i = 0; i < sys.size(); ++i) active += sys.active(i);
  const auto& b = sys.bodies()[0];
  EXPECT_EQ(b.n[0], 20u);
  EXPECT_EQ(b.n[2], 4u);
  EXPECT_EQ(active, nodes_inside(*disc.shape, h, {-10e-3, -10e-3, -2e-3}, b.n));
  EXPECT_LT(active, sys.size()); // the corners of the box are gone

  BodySpec bad = disc;
  bad.shape->radius = -1.;
  try {
    System s3({bad}, elastic_options(h));
    FAIL() << "a negative radius was accepted";
  } catch (const InvalidParameter& e) {
    EXPECT_EQ(e.parameter(), "disc/shape/radius");
  }
  BodySpec hollow = disc; // a difference that removes everything
  hollow.shape = Shape::difference(*disc.shape, {Shape::sphere({0., 0., 0.}, 1.)});
  try {
    System s4({hollow}, elastic_options(h));
    FAIL() << "a body without nodes was accepted";
  } catch (const InvalidParameter& e) {
    EXPECT_EQ(e.parameter(), "disc/shape");
  }
}

namespace {
// A bar along x, its lateral motion suppressed (uniaxial strain: 1-D), pushed at x = 0 by a
// prescribed velocity v0 on its first three layers (the horizon's depth).
struct Bar {
  static constexpr double h = 1e-3, v0 = 0.5;
  static constexpr std::size_t nx = 90, ny = 4, nz = 4;
  BodySpec spec() const {
    BodySpec b;
    b.name = "bar";
    b.material = unbreakable_granite();
    b.size = {nx * h, ny * h, nz * h};
    return b;
  }
  static PrescribedMotion lateral() {
    PrescribedMotion c;
    c.name = "lateral";
    c.region = Shape::box({-h, -h, -h}, {(nx + 2) * h, (ny + 2) * h, (nz + 2) * h});
    c.constrained = {false, true, true};
    return c;
  }
  static PrescribedMotion push() {
    PrescribedMotion c;
    c.name = "push";
    c.region = Shape::box({-h, -h, -h}, {4 * h, (ny + 2) * h, (nz + 2) * h});
    c.constrained = {true, false, false};
    c.value = {v0, 0., 0.};
    return c;
  }
};
double mean_vx(const System& s, double x0, double x1) {
  double v = 0.;
  std::size_t n = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.rx[i] >= x0 && s.rx[i] < x1) {
      v += s.vx[i];
      ++n;
    }
  return v / double(n);
}
} // namespace

// 1-D wave theory for a bar pushed at v0: a front at speed c behind which the particle velocity
// is v0 and the stress rho c v0, so the reaction is rho c v0 A; momentum grows as the reaction's
// impulse, and the boundary's work F v0 t splits evenly into kinetic and elastic energy. After
// the front reflects at the free end the particle velocity there doubles.
TEST(BoundaryConditions, PushedBarFollowsOneDimensionalWaveTheory) {
  Bar bar;
  System sys({bar.spec()}, elastic_options(Bar::h));
  sys.add_boundary(Bar::lateral());
  sys.add_boundary(Bar::push());
  sys.finalize();
  const double P0 = sys.momentum()[0], E0 = sys.energies().total(); // the pushed nodes move
  const double rho = bar.spec().material.density, A = Bar::ny * Bar::nz * Bar::h * Bar::h;
  const double L = Bar::nx * Bar::h;
  // the front: first time a cross-section's mean velocity passes v0 / 2
  const std::vector<double> probes{30e-3, 60e-3};
  std::vector<double> arrival(probes.size(), NAN);
  double impulse = 0., force_sum = 0.;
  std::size_t force_n = 0;
  const double dt = sys.dt();
  // 1-D wave theory on this lattice: under uniaxial strain eps a bond xi stretches by
  // eps xi_x^2 / |xi|^2, so the long-wave modulus of a node is M_i = 1/2 sum_j c xi_x^4 / |xi|^3 V
  // over the bonds it has (9K/5 inside, less near the lateral faces); the bar's is the mean over
  // a cross-section, and its wave speed sqrt(M / rho)
  double M = 0.;
  {
    const auto& st = sys.lattice().stencil();
    const double cm = micromodulus(bar.spec().material.bulk_modulus, 3. * Bar::h);
    for (std::size_t iy = 0; iy < Bar::ny; ++iy)
      for (std::size_t iz = 0; iz < Bar::nz; ++iz)
        for (const auto& o : st.offset) {
          const long jy = long(iy) + o[1], jz = long(iz) + o[2];
          if (jy < 0 || jz < 0 || jy >= long(Bar::ny) || jz >= long(Bar::nz)) continue;
          const double x = o[0] * Bar::h,
                       r = std::sqrt(double(o[0] * o[0] + o[1] * o[1] + o[2] * o[2])) * Bar::h;
          M += 0.5 * cm * x * x * x * x / (r * r * r) * Bar::h * Bar::h * Bar::h;
        }
    M /= double(Bar::ny * Bar::nz);
  }
  const double c_guess = std::sqrt(M / bar.spec().material.density);
  const double t_mid = 0.8 * L / c_guess; // before the reflection returns to the probes
  while (sys.time() < t_mid) {
    sys.step();
    const auto R = sys.boundary_reactions();
    impulse += R[1][0] * dt;
    if (sys.time() > 0.3 * t_mid) {
      force_sum += R[1][0];
      ++force_n;
    }
    for (std::size_t p = 0; p < probes.size(); ++p)
      if (std::isnan(arrival[p]) &&
          mean_vx(sys, probes[p] - 0.5 * Bar::h, probes[p] + 0.5 * Bar::h) > 0.5 * Bar::v0)
        arrival[p] = sys.time();
  }
  ASSERT_TRUE(std::isfinite(arrival[0]) && std::isfinite(arrival[1]));
  const double c = (probes[1] - probes[0]) / (arrival[1] - arrival[0]);
  EXPECT_NEAR(c / c_guess, 1., 0.05); // the front runs at the bar's long-wave speed
  // sigma = rho c v0 (the jump condition), from the measured c and the mean reaction
  const double F = force_sum / double(force_n);
  EXPECT_NEAR(F / (rho * c * Bar::v0 * A), 1., 0.05);
  EXPECT_NEAR(F / (rho * c_guess * Bar::v0 * A), 1., 0.01); // with the long-wave speed
  // behind the front the bar moves at v0
  EXPECT_NEAR(mean_vx(sys, 10e-3, 25e-3) / Bar::v0, 1., 0.05);
  // momentum: what the reaction put in (the lateral condition does no x-work)
  EXPECT_NEAR((sys.momentum()[0] - P0) / impulse, 1., 1e-9);
  // energy: total = boundary work (nothing dissipates), split about evenly
  const auto E = sys.energies();
  EXPECT_NEAR((E.total() - E0) / E.boundary_work, 1., 2e-3);
  EXPECT_NEAR(E.kinetic / E.elastic, 1., 0.1);
  // reflection at the free end x = L: the end region moves at 2 v0 once the front is back
  while (sys.time() < 1.15 * L / c) sys.step();
  EXPECT_NEAR(mean_vx(sys, L - 8e-3, L) / (2. * Bar::v0), 1., 0.12);
}

// A ramp of the prescribed velocity: the pushed nodes move by exactly the integral of the
// prescribed velocity (each step by the prescribed displacement's increment).
TEST(BoundaryConditions, PrescribedDisplacementIsFollowedExactly) {
  Bar bar;
  System sys({bar.spec()}, elastic_options(Bar::h));
  PrescribedMotion push = Bar::push();
  push.time_function.kind = TimeFunctionKind::ramp;
  push.time_function.t0 = 1e-6;
  push.time_function.t1 = 4e-6;
  sys.add_boundary(push);
  PrescribedMotion pull;
  pull.name = "pull";
  pull.kind = PrescribedKind::displacement;
  pull.region = Shape::box({86e-3, -1e-3, -1e-3}, {5e-3, 6e-3, 6e-3});
  pull.constrained = {true, false, false};
  pull.value = {2e-6, 0., 0.};
  pull.time_function.kind = TimeFunctionKind::table;
  pull.time_function.times = {0., 2e-6, 5e-6};
  pull.time_function.values = {0., 1., 0.5};
  sys.add_boundary(pull);
  sys.finalize();
  while (sys.time() < 6e-6) sys.step();
  const double t = sys.time();
  // ramp integral: 0.5 (t1 - t0) + (t - t1) past the ramp
  const double expect_push = Bar::v0 * (0.5 * 3e-6 + (t - 4e-6));
  for (std::size_t i = 0; i < sys.size(); ++i) {
    if (contains(push.region, sys.reference_position(i))) {
      EXPECT_NEAR(sys.position(i)[0] - sys.rx[i], expect_push, 1e-15) << i;
    }
    if (contains(pull.region, sys.reference_position(i))) {
      EXPECT_NEAR(sys.position(i)[0] - sys.rx[i], 2e-6 * 0.5, 1e-15) << i;
    }
  }
  EXPECT_EQ(sys.boundary_node_counts()[0], 4u * 4u * 3u);
  EXPECT_EQ(sys.boundary_node_counts()[1], 4u * 4u * 4u);
}

// Conditions that select nothing, or two on one component of a node, are refused at finalize.
TEST(BoundaryConditions, EmptyAndOverlappingRegionsAreRefused) {
  Bar bar;
  {
    System sys({bar.spec()}, elastic_options(Bar::h));
    PrescribedMotion away = Bar::push();
    away.name = "away";
    away.region = Shape::sphere({1., 1., 1.}, 1e-3);
    sys.add_boundary(away);
    try {
      sys.finalize();
      FAIL() << "an empty region was accepted";
    } catch (const InvalidParameter& e) {
      EXPECT_EQ(e.parameter(), "away/region");
    }
  }
  {
    System sys({bar.spec()}, elastic_options(Bar::h));
    sys.add_boundary(Bar::push());
    PrescribedMotion fix = Bar::push();
    fix.name = "fix";
    fix.value = {0., 0., 0.};
    sys.add_boundary(fix);
    EXPECT_THROW(sys.finalize(), InvalidParameter);
  }
  {
    System sys({bar.spec()}, elastic_options(Bar::h));
    PrescribedMotion none = Bar::push();
    none.constrained = {false, false, false};
    EXPECT_THROW(sys.add_boundary(none), InvalidParameter);
    PrescribedMotion ramp = Bar::push();
    ramp.time_function.kind = TimeFunctionKind::ramp;
    ramp.time_function.t0 = 2e-6;
    ramp.time_function.t1 = 1e-6;
    try {
      sys.add_boundary(ramp);
      FAIL() << "a ramp that ends before it starts was accepted";
    } catch (const InvalidParameter& e) {
      EXPECT_EQ(e.parameter(), "push/ramp_end");
    }
  }
}

// A run under boundary conditions resumed from a checkpoint ends bit-identical to the
// uninterrupted run: state, reactions and the boundary work (kept per node and component).
TEST(BoundaryConditions, CheckpointResumeIsBitIdentical) {
  Bar bar;
  auto make = [&] {
    auto s = std::make_unique<System>(std::vector<BodySpec>{bar.spec()}, elastic_options(Bar::h));
    PrescribedMotion push = Bar::push();
    push.time_function.kind = TimeFunctionKind::ramp;
    push.time_function.t1 = 2e-6;
    s->add_boundary(Bar::lateral());
    s->add_boundary(push);
    s->finalize();
    return s;
  };
  // one file per process: ctest runs this test under each kernel ISA at once
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("periscale_bc_ckpt_" + std::to_string(getpid()) + ".h5"))
                               .string();
  std::filesystem::remove(path);
  std::filesystem::remove(previous_checkpoint_path(path));
  auto ref = make();
  for (int n = 0; n < 80; ++n) {
    ref->step();
    if (n == 39) ref->write_checkpoint(path, "bc");
  }
  auto resumed = make();
  ASSERT_TRUE(resumed->read_checkpoint(path, "bc"));
  EXPECT_EQ(resumed->steps_done(), 40u);
  while (resumed->steps_done() < 80) resumed->step();
  EXPECT_EQ(resumed->state_hash(), ref->state_hash());
  EXPECT_EQ(resumed->boundary_reactions(), ref->boundary_reactions());
  EXPECT_EQ(resumed->boundary_work(), ref->boundary_work());
  EXPECT_GT(ref->boundary_work(), 0.);
  std::filesystem::remove(path);
  std::filesystem::remove(previous_checkpoint_path(path));
}

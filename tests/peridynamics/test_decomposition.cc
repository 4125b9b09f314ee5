// Domain decomposition of one impact run over MPI ranks (System::distribute), run by ctest under
// mpirun with 1, 2 and 3 ranks. The independent reference is the same problem on one rank
// (MPI_COMM_SELF), which every rank also computes: P ranks must give a bit-identical state
// (positions, velocities, bond states, plastic stretch), the same energies, damage and bond
// counts, for every bond model, on a lattice that is perturbed, heterogeneous, pre-cut (closed
// crack and open joint), fractured, in contact, and crossed by an ejected fragment; a checkpoint
// written on P ranks restarts on one; run_impact over the ranks gives the one-rank result.
#include "periscale/core/errors.h"
#include "periscale/peridynamics/bond_models.h"
#include "periscale/peridynamics/impact_run.h"
#include "periscale/peridynamics/measurements.h"
#include "periscale/peridynamics/system.h"
#include "periscale/randomfields/rng.h"

#include "contact_brute_force.h"

#include <gtest/gtest.h>
#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <memory>

using namespace periscale;
using namespace periscale::peridynamics;

namespace {

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int world_size() {
  int r = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &r);
  return r;
}

std::vector<BodySpec> bodies(double speed) {
  Material g = Material::westerly_granite();
  g.critical_stretch = 2.56e-4;
  return {{"impactor", Material::steel_4340(), {-4e-3, 0, 0}, {4e-3, 6e-3, 6e-3}, {speed, 0, 0}},
          {"column", g, {0, 0, 0}, {20e-3, 6e-3, 6e-3}, {0, 0, 0}}};
}

SolverOptions options(BondModel m, SurfaceCorrection sc = SurfaceCorrection::none) {
  SolverOptions o;
  o.spacing = 1e-3;
  o.bond_model = m;
  o.surface_correction = sc;
  return o;
}

// Every feature the kernel has a code path for: heterogeneous K, s0 and yield per node,
// perturbed reference positions, removed nodes, a closed-crack joint and an open cut, and a rear
// fragment thrown back at 1500 m/s through a slot cut into the column (it flies 8-13 mm in 100
// steps, past a rank cut, sliding in contact along the slot's walls, so its contact partners
// change owner while it flies).
bool in_slot(const System& s, std::size_t i) {
  const auto r = s.reference_position(i); // (rx holds the property window after finalize)
  return s.body_of(i) == 1 && r[1] < 2.5e-3 && r[2] < 2.5e-3;
}
// the part that changes no bond: random properties and perturbed reference positions
void prepare_fields(System& s) {
  randomfields::Xoshiro256pp rng(randomfields::stream_key(7, 0));
  const auto& col = s.bodies()[1];
  for (std::size_t i = col.first; i < col.first + col.size(); ++i) {
    s.bulk_modulus[i] *= 0.7 + 0.6 * rng.uniform_open();
    s.critical_stretch[i] *= 0.5 + rng.uniform_open();
    s.yield_strength[i] *= 0.6 + 0.8 * rng.uniform_open();
    s.shear_modulus[i] *= 0.7 + 0.6 * rng.uniform_open();
    s.density[i] *= 0.8 + 0.4 * rng.uniform_open();
  }
  s.perturb_reference_positions(0.05, 11);
  s.perturb_reference_positions(0.02, 12, 1); // a second one, of the column only
}
void prepare(System& s) {
  prepare_fields(s);
  const auto& col = s.bodies()[1];
  s.break_bonds_through_slab({8e-3, 0, 0}, {1, 0, 0}, 0., 1, bond_cut);
  s.break_bonds_through_slab({17.5e-3, 0, 0}, {1, 0, 0}, 0., 1, bond_broken);
  for (std::size_t i = col.first; i < col.first + col.size(); ++i) {
    if (!in_slot(s, i)) continue;
    if (s.rx[i] > 17.5e-3)
      s.vx[i] = -1500.;
    else if (s.rx[i] > 4.5e-3)
      s.remove_node(i);
  }
}

// the leading x of the fragment [m], from every node's current x
double fragment_front(const System& s, const std::vector<double>& px) {
  double x = 1.;
  for (std::size_t i = s.bodies()[1].first; i < s.size(); ++i)
    if (in_slot(s, i) && s.reference_position(i)[0] > 17.5e-3) x = std::min(x, px[i]);
  return x;
}

struct Outcome {
  std::uint64_t hash = 0;
  Energies energies;
  std::vector<double> damage, px, vx, plastic;
  std::vector<std::uint8_t> state;
  std::vector<std::size_t> labels; // connected pieces over intact bonds
  std::vector<Fragment> fragments;
  SpallResult spall;                      // of the column against its pieces at t = 0
  std::size_t half_bonds = 0, ghosts = 0; // ghosts: the most any rank held in any step
  double fragment_front = 0.;
  std::vector<double> cuts; // column x [m] where a rank's nodes begin
};

// The prepared problem on one rank (MPI_COMM_NULL) or spread over comm.
std::unique_ptr<System> prepared_system(BondModel m, MPI_Comm comm, bool bond_changes = true,
                                        SurfaceCorrection sc = SurfaceCorrection::none) {
  auto s = std::make_unique<System>(bodies(300.), options(m, sc));
  if (bond_changes)
    prepare(*s);
  else
    prepare_fields(*s);
  if (comm != MPI_COMM_NULL) s->distribute(comm);
  s->finalize();
  return s;
}

Outcome run(BondModel m, MPI_Comm comm, int steps, const std::string& checkpoint = "",
            int checkpoint_at = -1, bool bond_changes = true,
            SurfaceCorrection sc = SurfaceCorrection::none) {
  const auto sys = prepared_system(m, comm, bond_changes, sc);
  System& s = *sys;
  const auto initial_labels = owned_fragment_labels(s); // as run_impact keeps them
  std::size_t ghosts = 0;
  for (int n = 0; n < steps; ++n) {
    s.step();
    ghosts = std::max(ghosts, s.ghost_nodes());
    if (n + 1 == checkpoint_at) // collective: every rank writes its own nodes, no gather first
      s.write_checkpoint(checkpoint, "sig");
  }
  Outcome r;
  r.energies = s.energies(); // collective, from the owners' rows
  r.damage = s.damage();
  r.half_bonds = s.half_bonds();
  // collective, from each rank's bond window (no gathered bond states)
  r.labels = fragment_labels(s);
  if (comm != MPI_COMM_NULL) {
    const std::size_t first = s.owned_nodes()[0];
    double x = first < s.size() && s.body_of(first) == 1 ? s.reference_position(first)[0] : -1.;
    r.cuts.resize(std::size_t(world_size()));
    MPI_Allgather(&x, 1, MPI_DOUBLE, r.cuts.data(), 1, MPI_DOUBLE, comm);
  }
  // collective, from each rank's own nodes: nothing gathered (before gathered_kinematics, which
  // the comparison of whole arrays below needs)
  r.hash = s.state_hash();
  r.fragments = find_fragments(s, 19.5e-3);
  r.spall = detect_spall(s, initial_labels, 1, 19.5e-3, 1e-4);
  // a rank holds positions and velocities of its property window and its ghosts only
  const auto pw = s.property_window();
  EXPECT_EQ(s.px.size(), pw[1] - pw[0] + s.ghost_nodes());
  EXPECT_EQ(s.vz.size(), s.px.size());
  r.ghosts = ghosts;
  if (comm != MPI_COMM_NULL)
    MPI_Allreduce(MPI_IN_PLACE, &r.ghosts, 1, MPI_UNSIGNED_LONG, MPI_MAX, comm);
  const auto k = s.gathered_kinematics();
  r.px = k[0];
  r.vx = k[3];
  r.fragment_front = fragment_front(s, r.px);
  r.state = s.gathered_bond_state();
  r.plastic = s.gathered_plastic_stretch();
  return r;
}

void expect_identical(const Outcome& a, const Outcome& b) {
  EXPECT_EQ(a.hash, b.hash);
  EXPECT_EQ(a.px, b.px);
  EXPECT_EQ(a.vx, b.vx);
  EXPECT_EQ(a.state, b.state);
  EXPECT_EQ(a.plastic, b.plastic);
  EXPECT_EQ(a.damage, b.damage);
  EXPECT_EQ(a.half_bonds, b.half_bonds);
  EXPECT_EQ(a.labels, b.labels);
  ASSERT_EQ(a.fragments.size(), b.fragments.size());
  for (std::size_t f = 0; f < a.fragments.size(); ++f) {
    EXPECT_EQ(a.fragments[f].nodes, b.fragments[f].nodes);
    EXPECT_EQ(a.fragments[f].mass, b.fragments[f].mass);
    EXPECT_EQ(a.fragments[f].centroid, b.fragments[f].centroid);
    EXPECT_EQ(a.fragments[f].velocity, b.fragments[f].velocity);
    EXPECT_EQ(a.fragments[f].body, b.fragments[f].body);
    EXPECT_EQ(a.fragments[f].touches_rear_face, b.fragments[f].touches_rear_face);
  }
  EXPECT_EQ(a.spall.spalled, b.spall.spalled);
  EXPECT_EQ(a.spall.pieces, b.spall.pieces);
  EXPECT_EQ(a.spall.mass, b.spall.mass);
  EXPECT_EQ(std::memcmp(&a.spall.velocity_x, &b.spall.velocity_x, sizeof(double)), 0);
  EXPECT_EQ(a.energies.kinetic, b.energies.kinetic);
  EXPECT_EQ(a.energies.elastic, b.energies.elastic);
  EXPECT_EQ(a.energies.contact, b.energies.contact);
}

class Decomposition : public ::testing::TestWithParam<BondModel> {};

TEST_P(Decomposition, RanksGiveTheOneRankStateBitForBit) {
  const BondModel m = GetParam();
  const int steps = 100;
  const Outcome one = run(m, MPI_COMM_NULL, steps);
  const Outcome many = run(m, MPI_COMM_WORLD, steps);
  expect_identical(one, many);
  // the comparison covers failure, contact and the fragment's flight
  double damage = 0.;
  for (double d : one.damage) damage += d;
  EXPECT_GT(damage, 1.);
  EXPECT_GT(one.energies.contact, 0.);
  // pieces: the fragment (cut free at 17.5 mm, as long as a rank's share of the column) is its
  // own piece, apart from the column and the impactor
  EXPECT_GE(one.fragments.size(), 3u);
  // in the paper's (micro-plastic) model the slot fragment tears out of the rear piece it
  // belonged to at t = 0 within these steps: a spall, so the per-piece sums along the ranks have
  // a piece to find (the other models have not torn it free yet: no spall, compared alike)
  if (m == BondModel::microplastic) {
    EXPECT_TRUE(one.spall.spalled);
    EXPECT_GT(one.spall.mass, 0.);
  }
  // it flew from x = 18 mm past a rank cut
  EXPECT_LT(one.fragment_front, 13e-3);
  if (world_size() > 1) {
    EXPECT_TRUE(std::any_of(many.cuts.begin(), many.cuts.end(),
                            [&](double x) { return x > one.fragment_front && x < 18e-3; }))
        << "front " << one.fragment_front;
  }
}

// Without a set-up step that changes a bond, the bond states are never allocated whole: each rank
// allocates its window at finalize and reads the lattice's states before (the set-up peak of a
// distributed run is then the per-node arrays alone); the result is still the one-rank result.
TEST_P(Decomposition, WithoutSetUpBondChangesEachRankAllocatesOnlyItsWindow) {
  const BondModel m = GetParam();
  {
    System s(bodies(300.), options(m));
    prepare_fields(s);
    s.distribute(MPI_COMM_WORLD);
    EXPECT_TRUE(s.bond_state.empty()); // nothing changed a bond: not allocated yet
    // what reads them says so instead of reading an empty array
    EXPECT_THROW(s.damage(), std::logic_error);
    EXPECT_THROW(fragment_labels(s), std::logic_error);
    s.finalize();
    const auto w = s.bond_window();
    EXPECT_EQ(s.bond_state.size(), s.stencil_size() * (w[1] - w[0]));
  }
  const Outcome one = run(m, MPI_COMM_NULL, 100, "", -1, false);
  const Outcome many = run(m, MPI_COMM_WORLD, 100, "", -1, false);
  expect_identical(one, many);
  double damage = 0.;
  for (double d : one.damage) damage += d;
  EXPECT_GT(damage, 1.); // bonds broke during the run
}

// After finalize a rank keeps the property fields (and the micromodulus, the lps scratch) of its
// property window only, which holds its bond window and R slabs more each side, and the
// accelerations of its bond window; the values are the one-rank values of those nodes (the
// run's bit-identity above covers the kernel and the contact springs that read them).
TEST_P(Decomposition, PropertyFieldsHoldTheRankWindowWithTheOneRankValues) {
  const BondModel m = GetParam();
  const auto one = prepared_system(m, MPI_COMM_NULL);
  const auto many = prepared_system(m, MPI_COMM_WORLD);
  const std::size_t N = one->size();
  const auto p = many->property_window(), w = many->bond_window();
  const auto own = many->owned_nodes();
  EXPECT_LE(p[0], w[0]);
  EXPECT_GE(p[1], w[1]);
  EXPECT_LE(p[0], own[0]);
  EXPECT_GE(p[1], own[1]);
  EXPECT_EQ(one->property_window()[0], 0u);
  EXPECT_EQ(one->property_window()[1], N);
  const std::vector<double> System::*fields[] = {&System::density, &System::bulk_modulus,
                                                 &System::yield_strength, &System::critical_stretch,
                                                 &System::shear_modulus};
  for (auto f : fields) {
    const auto& mine = (*many).*f;
    const auto& all = (*one).*f;
    ASSERT_EQ(all.size(), N);
    ASSERT_EQ(mine.size(), p[1] - p[0]);
    for (std::size_t i = p[0]; i < p[1]; ++i) ASSERT_EQ(mine[i - p[0]], all[i]) << i;
  }
  for (std::size_t i = own[0]; i < own[1]; ++i) ASSERT_EQ(many->node_mass(i), one->node_mass(i));
  // reference positions (a lattice perturbed twice, once all bodies, once the column): held
  // over the property window; any other node's recomputed from the lattice and the recorded
  // perturbations, bit for bit the one-rank value
  const std::vector<double> System::*reference[] = {&System::rx, &System::ry, &System::rz};
  const double h = one->options().spacing;
  for (std::size_t a = 0; a < 3; ++a) {
    const auto& mine = (*many).*reference[a];
    const auto& all = (*one).*reference[a];
    ASSERT_EQ(all.size(), N);
    ASSERT_EQ(mine.size(), p[1] - p[0]);
    for (std::size_t i = p[0]; i < p[1]; ++i) ASSERT_EQ(mine[i - p[0]], all[i]) << i;
    std::size_t perturbed = 0;
    for (std::size_t i = 0; i < N; ++i) {
      const double r = many->reference_position(i)[a], r1 = one->reference_position(i)[a];
      ASSERT_EQ(std::memcmp(&r, &all[i], sizeof r), 0) << "node " << i << " axis " << a;
      ASSERT_EQ(std::memcmp(&r1, &all[i], sizeof r), 0) << "node " << i << " axis " << a;
      const auto& b = one->bodies()[std::size_t(one->body_of(i))];
      const std::size_t q = i - b.first,
                        c[3] = {q / (b.n[1] * b.n[2]), (q / b.n[2]) % b.n[1], q % b.n[2]};
      perturbed += std::abs(all[i] - (b.origin[a] + double(c[a]) * h)) > 1e-9 * h;
    }
    EXPECT_GT(perturbed, N / 2); // the recomputation has perturbations to replay
  }
  // accelerations over the bond window, the one-rank values (finalize computed them) on the
  // rank's own nodes
  for (const auto* a : {&many->ax, &many->ay, &many->az}) ASSERT_EQ(a->size(), w[1] - w[0]);
  for (std::size_t i = own[0]; i < own[1]; ++i) {
    ASSERT_EQ(many->ax[i - w[0]], one->ax[i]) << i;
    ASSERT_EQ(many->ay[i - w[0]], one->ay[i]) << i;
    ASSERT_EQ(many->az[i - w[0]], one->az[i]) << i;
  }
  if (world_size() > 1) {
    EXPECT_LT(p[1] - p[0], N); // the 20-slab column over 2-3 ranks: less than every node
    EXPECT_THROW(many->finalize(), std::logic_error); // would read the cut fields
  }
  if (is_state_based(m))
    for (std::size_t i = own[0]; i < own[1]; i += 37) {
      EXPECT_EQ(many->weighted_volume_and_dilatation(i), one->weighted_volume_and_dilatation(i));
      EXPECT_EQ(many->elastic_energy_density(i), one->elastic_energy_density(i));
    }
}

// The energy surface correction (bond-based models only) scales each bond by the mean of its
// ends' factors, computed in finalize from the bonds of each rank's property window: P ranks give
// the one-rank state, and the correction changes that state (it acts on this problem).
TEST_P(Decomposition, EnergySurfaceCorrectionGivesTheOneRankState) {
  const BondModel m = GetParam();
  if (is_state_based(m)) { // rejected there: its weighted volume m already follows free surfaces
    EXPECT_THROW(prepared_system(m, MPI_COMM_WORLD, true, SurfaceCorrection::energy),
                 InvalidParameter);
    return;
  }
  const int steps = 60;
  const Outcome one = run(m, MPI_COMM_NULL, steps, "", -1, true, SurfaceCorrection::energy);
  const Outcome many = run(m, MPI_COMM_WORLD, steps, "", -1, true, SurfaceCorrection::energy);
  expect_identical(one, many);
  const Outcome uncorrected = run(m, MPI_COMM_NULL, steps);
  EXPECT_NE(one.hash, uncorrected.hash);
  EXPECT_NE(one.px, uncorrected.px);
}

TEST_P(Decomposition, CheckpointOnAllRanksRestartsOnOne) {
  const BondModel m = GetParam();
  const auto path =
      (std::filesystem::temp_directory_path() /
       ("periscale_dd_ckpt_" + std::to_string(world_size()) + "_" + std::to_string(int(m)) + ".h5"))
          .string();
  if (world_rank() == 0) std::filesystem::remove(path);
  MPI_Barrier(MPI_COMM_WORLD);
  const Outcome ref = run(m, MPI_COMM_NULL, 50);
  run(m, MPI_COMM_WORLD, 30, path, 30); // writes at step 30 on every rank count
  // written by all ranks with parallel HDF5 (one rank: the serial writer)
  EXPECT_EQ(h5::File::open_read(path).double_attribute("/", "written_by_ranks"),
            double(world_size()));
  // restart on one rank (each rank on its own) and on all ranks again
  for (MPI_Comm comm : {MPI_COMM_NULL, MPI_COMM_WORLD}) {
    const auto sys = prepared_system(m, comm);
    System& s = *sys;
    ASSERT_TRUE(s.read_checkpoint(path, "sig"));
    EXPECT_EQ(s.steps_done(), 30u);
    while (s.steps_done() < 50) s.step();
    EXPECT_EQ(s.state_hash(), ref.hash);
    EXPECT_EQ(s.gathered_kinematics()[0], ref.px);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  if (world_rank() == 0) {
    std::filesystem::remove(path);
    std::filesystem::remove(previous_checkpoint_path(path));
  }
}

INSTANTIATE_TEST_SUITE_P(AllBondModels, Decomposition,
                         ::testing::Values(BondModel::elastic_brittle, BondModel::microelastic,
                                           BondModel::microplastic, BondModel::lps),
                         [](const auto& i) { return to_string(i.param); });

// A failing checkpoint write fails on every rank alike, in the collective phase (a directory
// that does not exist) and in rank 0's serial phase (the caller's datasets throw), leaves no
// file under the checkpoint's name nor a temporary one, and the ranks go on stepping together.
// Set-up bond changes are recorded and applied when finalize allocates the bond states (a rank
// never holds every node's). Checked against a plain eager reference written here: the lattice's
// states, then each change applied in call order to the whole array (a removed node's bonds
// absent both ways; a joint marks the intact bonds it separates and counts them). Joints
// overlap, nodes are removed before and after them, the lattice is perturbed.
TEST(Decomposition, RecordedSetUpChangesEqualAnEagerReference) {
  SolverOptions o = options(BondModel::microplastic);
  std::vector<BodySpec> specs = bodies(0.);
  System s(specs, o);
  s.perturb_reference_positions(0.2, 3);
  const std::size_t N = s.size(), K = s.stencil_size();
  std::vector<std::uint8_t> ref(K * N, bond_absent); // [k * N + i]
  for (const auto& b : s.bodies())
    for (std::size_t q = 0; q < b.size(); ++q) {
      const long c[3] = {long(q / (b.n[1] * b.n[2])), long((q / b.n[2]) % b.n[1]),
                         long(q % b.n[2])};
      for (std::size_t k = 0; k < K; ++k) {
        bool inside = true;
        for (int a = 0; a < 3; ++a) {
          const long x = c[a] + s.stencil().offset[k][a];
          inside = inside && x >= 0 && x < long(b.n[a]);
        }
        ref[k * N + b.first + q] = inside ? bond_intact : bond_absent;
      }
    }
  auto partner = [&](std::size_t i, std::size_t k) {
    return std::size_t(std::int64_t(i) + s.bodies()[std::size_t(s.body_of(i))].linear_offset[k]);
  };
  auto remove = [&](std::size_t i) {
    s.remove_node(i);
    for (std::size_t k = 0; k < K; ++k) {
      if (ref[k * N + i] == bond_absent) continue;
      const std::size_t j = partner(i, k);
      ref[k * N + i] = bond_absent;
      for (std::size_t m = 0; m < K; ++m)
        if (partner(j, m) == i) ref[m * N + j] = bond_absent;
    }
  };
  auto joint = [&](std::array<double, 3> p, std::array<double, 3> n, double t, int body,
                   std::uint8_t mark) {
    const std::size_t got = s.break_bonds_through_slab(p, n, t, body, mark);
    const double nn = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (t > 0)
      for (auto& x : n) x /= nn;
    std::size_t count = 0;
    for (std::size_t i = 0; i < N; ++i)
      for (std::size_t k = 0; k < K; ++k) {
        if (ref[k * N + i] != bond_intact || (body >= 0 && s.body_of(i) != body)) continue;
        const std::size_t j = partner(i, k);
        auto side = [&](std::size_t a) {
          const auto r = s.reference_position(a);
          return (r[0] - p[0]) * n[0] + (r[1] - p[1]) * n[1] + (r[2] - p[2]) * n[2];
        };
        const double si = side(i), sj = side(j);
        const bool apart = t > 0 ? !((si >= t / 2 && sj >= t / 2) || (si <= -t / 2 && sj <= -t / 2))
                                 : (si < 0) != (sj < 0);
        if (apart) ref[k * N + i] = mark, ++count;
      }
    EXPECT_EQ(got, count);
    EXPECT_GT(got, 0u);
  };
  const std::size_t col = s.bodies()[1].first;
  for (std::size_t i = col + 5 * 36; i < col + 5 * 36 + 7; ++i) remove(i); // before any joint
  joint({8e-3, 0, 0}, {1, 0.3, 0}, 0., 1, bond_cut);
  joint({8.4e-3, 2e-3, 0}, {1, -0.2, 0.5}, 1.6e-3, -1, bond_broken); // overlaps the first
  remove(col + 8 * 36 + 14); // on the first joint: its cut bonds become absent
  for (std::size_t i = col + 12 * 36; i < col + 13 * 36; i += 5) remove(i);
  joint({-1e-3, 0, 0}, {1, 0, 0}, 0., 0, bond_broken); // the impactor only
  joint({15e-3, 0, 0}, {0.2, 1, 0}, 0., -1, bond_cut);
  EXPECT_TRUE(s.bond_state.empty()); // recorded only
  // applied to the reference positions finalize finds: perturbing now would move the joints
  EXPECT_THROW(s.perturb_reference_positions(0.1, 4), std::logic_error);
  s.distribute(MPI_COMM_WORLD);
  s.finalize();
  EXPECT_EQ(s.gathered_bond_state(), ref);
  const auto w = s.bond_window();
  EXPECT_EQ(s.bond_state.size(), K * (w[1] - w[0])); // never every node's (under several ranks)
}

TEST(Decomposition, FailedCheckpointFailsOnEveryRankAndLeavesNoFile) {
  const auto sys = prepared_system(BondModel::microplastic, MPI_COMM_WORLD);
  System& s = *sys;
  s.step();
  EXPECT_THROW(s.write_checkpoint("/nonexistent_periscale_dir/ckpt.h5", "sig"), std::runtime_error);
  const auto dir = std::filesystem::temp_directory_path() /
                   ("periscale_dd_fail_" + std::to_string(world_size()));
  if (world_rank() == 0) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const auto path = (dir / "ckpt.h5").string();
  EXPECT_THROW(
      s.write_checkpoint(path, "sig", [](h5::File&) { throw std::runtime_error("extra failed"); }),
      std::runtime_error);
  MPI_Barrier(MPI_COMM_WORLD);
  EXPECT_TRUE(std::filesystem::is_empty(dir)); // neither ckpt.h5 nor ckpt.h5.tmp.*
  s.step();                                    // still in lockstep
  s.write_checkpoint(path, "sig");
  EXPECT_TRUE(std::filesystem::exists(path));
  MPI_Barrier(MPI_COMM_WORLD);
  if (world_rank() == 0) std::filesystem::remove_all(dir);
}

TEST(Decomposition, OwnedRangesCoverEveryNodeOnceBalancedByBonds) {
  System s(bodies(300.), options(BondModel::microplastic));
  s.distribute(MPI_COMM_WORLD);
  s.finalize();
  const auto own = s.owned_nodes();
  std::vector<unsigned long> range{own[0], own[1]};
  std::vector<unsigned long> all(2 * std::size_t(world_size()));
  MPI_Allgather(range.data(), 2, MPI_UNSIGNED_LONG, all.data(), 2, MPI_UNSIGNED_LONG,
                MPI_COMM_WORLD);
  EXPECT_EQ(all.front(), 0u);
  EXPECT_EQ(all.back(), s.size());
  for (int q = 1; q < world_size(); ++q) EXPECT_EQ(all[2 * q], all[2 * q - 1]);
  // forward half-bonds per rank within one slab's bonds of the mean (slab-granular cut)
  const auto& col = s.bodies()[1];
  const std::size_t K = s.stencil_size(), slab = col.n[1] * col.n[2];
  unsigned long mine = 0;
  for (std::size_t k = K / 2; k < K; ++k)
    for (std::size_t i = own[0]; i < own[1]; ++i)
      mine += s.bond_state[s.bond_slot(i, k)] != bond_absent;
  unsigned long lo = mine, hi = mine;
  MPI_Allreduce(MPI_IN_PLACE, &lo, 1, MPI_UNSIGNED_LONG, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &hi, 1, MPI_UNSIGNED_LONG, MPI_MAX, MPI_COMM_WORLD);
  EXPECT_LE(double(hi - lo), double(2 * slab * K / 2)) << "lo " << lo << " hi " << hi;
  // The per-bond doubles (here the plastic stretch) are held for the bond window only: the
  // owned nodes and at most R = 3 slabs either side, so their memory falls with the rank count.
  const auto w = s.bond_window();
  EXPECT_LE(w[0], own[0]);
  EXPECT_GE(w[1], own[1]);
  EXPECT_LE(own[0] - w[0], 3 * slab);
  EXPECT_LE(w[1] - own[1], 3 * slab);
  EXPECT_EQ(s.plastic_stretch.size(), K / 2 * (w[1] - w[0])); // once per bond
  EXPECT_EQ(s.bond_state.size(), K * (w[1] - w[0]));          // the bond states too
  if (world_size() > 1) {
    EXPECT_LT(w[1] - w[0], s.size());
  }
}

// Independent reference: a brute-force double loop over all node pairs (as in
// ContactListMatchesBruteForceDenseAndSparse on one rank). Each rank lists its own nodes'
// partners from its nodes and the other ranks' nodes within reach of its bounding box, whose
// owners send them (no gather of every position); the lists of all ranks together must be the
// full list: dense and hashed (a far body) grids, quiet and strongly displaced lattices.
// A rank holds positions and velocities for its property window and for ghosts only. Here a
// third body (a pellet, the last nodes: owned by the last rank) is pressed against the side of
// the column's front (owned by the first rank), so each of those ranks has contact partners far
// beyond its window from the first step on: ghosts whose positions come from their owners every
// step. Against one rank, bit for bit: the state, the energies (contact included) and, after
// share_nodes has made far nodes ghosts mid-run (which moves the ghost slots), the rest of the
// run; the shared nodes read their owners' values.
TEST(Decomposition, FarContactPartnersAreGhostsWithTheOneRankState) {
  auto make = [](MPI_Comm comm) {
    auto b = bodies(300.);
    b.push_back({"pellet",
                 Material::westerly_granite(),
                 {2e-3, 6e-3, 1e-3},
                 {3e-3, 2e-3, 3e-3},
                 {0, -150., 0}});
    auto s = std::make_unique<System>(b, options(BondModel::microplastic));
    if (comm != MPI_COMM_NULL) s->distribute(comm);
    s->finalize();
    return s;
  };
  const auto one = make(MPI_COMM_NULL), many = make(MPI_COMM_WORLD);
  const auto& pellet = one->bodies()[2];
  std::vector<std::size_t> far; // a pellet node, the column's rear corner, the impactor's first
  far.push_back(pellet.first + pellet.size() / 2);
  far.push_back(one->bodies()[1].first + one->bodies()[1].size() - 1);
  far.push_back(0);
  std::size_t ghosts = 0, checked = 0;
  const auto pw = many->property_window();
  for (int n = 0; n < 60; ++n) {
    const std::size_t rebuilds = many->contact_rebuilds();
    one->step();
    many->step();
    ghosts = std::max(ghosts, many->ghost_nodes());
    // every ghost other than the shared ones is a contact partner: its owner's position of this
    // step (received into its slot, which share_nodes below moves)
    for (std::size_t i = 0; i < many->size(); ++i) {
      if ((i >= pw[0] && i < pw[1]) || std::find(far.begin(), far.end(), i) != far.end()) continue;
      try {
        ASSERT_EQ(many->position(i), one->position(i)) << "ghost " << i << " step " << n;
        checked += many->contact_rebuilds() == rebuilds; // received, not from a rebuild
      } catch (const std::logic_error&) {                // not held here
      }
    }
    if (n == 29 || n == 40) {
      // (at 40 nodes of small index: new ghosts ahead of those held, which moves their slots;
      // the step after 40 rebuilds no contact list)
      const auto& col = one->bodies()[1];
      if (n == 40) far.insert(far.end(), {5, col.first + 19 * col.n[1] * col.n[2] + 1});
      many->share_nodes(far);
      const auto all = one->gathered_kinematics();
      for (auto i : far) {
        EXPECT_EQ(many->position(i), one->position(i)) << i;
        EXPECT_EQ(many->velocity(i), one->velocity(i)) << i;
        EXPECT_EQ(many->position(i)[0], all[0][i]);
      }
    }
  }
  EXPECT_EQ(many->state_hash(), one->state_hash());
  const auto a = one->gathered_kinematics(), b = many->gathered_kinematics();
  for (std::size_t c = 0; c < 6; ++c) EXPECT_EQ(a[c], b[c]) << "component " << c;
  const Energies ea = one->energies(), eb = many->energies();
  EXPECT_GT(ea.contact, 0.); // the pellet presses on the column
  EXPECT_EQ(ea.kinetic, eb.kinetic);
  EXPECT_EQ(ea.elastic, eb.elastic);
  EXPECT_EQ(ea.contact, eb.contact);
  // the pellet was slowed by the contact (its mean vy rose from -150 m/s)
  double vy = 0.;
  for (std::size_t i = pellet.first; i < pellet.first + pellet.size(); ++i) vy += a[4][i];
  EXPECT_GT(vy / double(pellet.size()), -149.);
  if (world_size() > 1) {
    unsigned long most = ghosts, seen = checked;
    MPI_Allreduce(MPI_IN_PLACE, &most, 1, MPI_UNSIGNED_LONG, MPI_MAX, MPI_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, &seen, 1, MPI_UNSIGNED_LONG, MPI_SUM, MPI_COMM_WORLD);
    EXPECT_GT(seen, 100u); // ghost positions checked in steps without a list rebuild
    // at least the pellet's bottom layer (3 x 3 nodes), far beyond the first rank's window
    EXPECT_GE(most, 9u);
    // a rank holds no other node's position: asking for one is an error, not a stale value
    std::size_t outside = SIZE_MAX;
    for (std::size_t i = 0; i < many->size() && outside == SIZE_MAX; ++i)
      if ((i < pw[0] || i >= pw[1]) && std::find(far.begin(), far.end(), i) == far.end()) {
        bool ghost = true;
        try {
          many->kinematic_slot(i);
        } catch (const std::logic_error&) {
          ghost = false;
        }
        if (!ghost) outside = i;
      }
    EXPECT_NE(outside, SIZE_MAX);
    EXPECT_LT(many->px.size(), many->size());
  }
}

TEST(Decomposition, ContactListsOverRanksMatchBruteForce) {
  const double h = 1e-3;
  struct Case {
    double far, perturbation, displacement; // [m], [spacings], [spacings]
  };
  for (const Case c :
       {Case{0., 0., 0.}, Case{1., 0., 0.}, Case{0., 0.2, 0.05}, Case{0., 0.2, 0.9}}) {
    std::vector<BodySpec> b{
        {"a", Material::westerly_granite(), {0, 0, 0}, {6e-3, 4e-3, 4e-3}, {0, 0, 0}},
        {"b", Material::steel_4340(), {6e-3, 0, 0}, {3e-3, 4e-3, 4e-3}, {0, 0, 0}}};
    if (c.far > 0)
      b.push_back({"c", Material::westerly_granite(), {c.far, c.far, c.far}, {3e-3, 3e-3, 3e-3}});
    System sys(b, options(BondModel::elastic_brittle));
    const std::vector<double> lx = sys.rx, ly = sys.ry, lz = sys.rz; // lattice positions
    if (c.perturbation > 0) sys.perturb_reference_positions(c.perturbation, 7);
    for (std::size_t i = 0; i < sys.size(); ++i) { // the same displacement on every rank
      const double u = c.displacement * h;
      sys.px[i] += u * std::sin(1.3 * double(i));
      sys.py[i] += u * std::cos(2.1 * double(i));
      sys.pz[i] += u * std::sin(0.7 * double(i) + 1.);
    }
    const std::vector<double> x = sys.px, y = sys.py, z = sys.pz;
    sys.distribute(MPI_COMM_WORLD);
    sys.finalize(); // builds the lists from the displaced positions
    unsigned long pairs = sys.contact_pairs();
    MPI_Allreduce(MPI_IN_PLACE, &pairs, 1, MPI_UNSIGNED_LONG, MPI_SUM, MPI_COMM_WORLD);
    const unsigned long brute = brute_force_contact_pairs(sys, lx, ly, lz, x, y, z).all;
    EXPECT_EQ(pairs, brute) << c.far << " " << c.perturbation << " " << c.displacement;
    EXPECT_GT(brute, 0u);
  }
}

// The damage-plane measurement sums slabs on their owners: the same plane on every rank count,
// for a column cut at x = 15.5 mm whose rear part moves away, from every node's damage or from
// the own nodes' (owned_damage: what run_impact passes, nothing gathered).
TEST(Decomposition, DamagePlaneIsTheOneRankPlane) {
  auto make = [](MPI_Comm comm) {
    auto s = std::make_unique<System>(bodies(0.), options(BondModel::microplastic));
    s->break_bonds_through_slab({15.5e-3, 0, 0}, {1, 0, 0}, 0., 1, bond_broken);
    for (std::size_t i = s->bodies()[1].first; i < s->size(); ++i)
      if (s->rx[i] > 15.5e-3) s->vx[i] = 5.;
    if (comm != MPI_COMM_NULL) s->distribute(comm);
    s->finalize();
    return s;
  };
  const auto one = make(MPI_COMM_NULL), many = make(MPI_COMM_WORLD);
  const auto a = damage_plane(*one, one->damage(), 1, 0.2);
  const auto b = damage_plane(*many, many->damage(), 1, 0.2);
  const auto c = damage_plane(*many, many->owned_damage(), 1, 0.2);
  ASSERT_TRUE(a.found);
  for (const auto& r : {b, c}) {
    EXPECT_EQ(a.found, r.found);
    EXPECT_EQ(a.x, r.x);
    EXPECT_EQ(a.damage, r.damage);
    EXPECT_EQ(a.opening_speed, r.opening_speed);
  }
  // the owned damage is the gathered one's own part
  const auto own = many->owned_nodes();
  const auto all = many->damage(), mine = many->owned_damage();
  ASSERT_EQ(mine.size(), own[1] - own[0]);
  for (std::size_t i = own[0]; i < own[1]; ++i) ASSERT_EQ(mine[i - own[0]], all[i]) << i;
  EXPECT_THROW(damage_plane(*many, std::vector<double>(3), 1, 0.2), std::invalid_argument);
  EXPECT_EQ(one->momentum(), many->momentum());
  EXPECT_EQ(section_velocity_x(*one, 1), section_velocity_x(*many, 1)); // collective
}

// Rear ejection from each rank's own nodes (median by a bisection over all-reduced counts, masses
// by running sums along the ranks): the one-rank values (median by nth_element) bit for bit,
// for speeds spread over the column with a fast rear part.
TEST(Decomposition, RearEjectionIsTheOneRankValue) {
  auto make = [](MPI_Comm comm) {
    auto s = std::make_unique<System>(bodies(0.), options(BondModel::elastic_brittle));
    for (std::size_t i = s->bodies()[1].first; i < s->size(); ++i) {
      s->vx[i] = 10. + 0.37 * double(i % 97) + (s->rx[i] > 15.5e-3 ? 150. : 0.);
      s->vy[i] = 0.01 * double(i % 13);
    }
    if (comm != MPI_COMM_NULL) s->distribute(comm);
    s->finalize();
    return s;
  };
  const auto one = make(MPI_COMM_NULL), many = make(MPI_COMM_WORLD);
  for (double excess : {20., 99.}) {
    const auto a = rear_ejection(*one, 1, 0.25, excess);
    const auto b = rear_ejection(*many, 1, 0.25, excess);
    EXPECT_GT(a.mass_fraction, 0.); // the fast rear part is there
    EXPECT_LT(a.mass_fraction, 0.5);
    EXPECT_EQ(std::memcmp(&a.bulk_speed, &b.bulk_speed, sizeof(double)), 0)
        << a.bulk_speed << " " << b.bulk_speed;
    EXPECT_EQ(a.mass_fraction, b.mass_fraction);
    EXPECT_EQ(a.mean_speed, b.mean_speed);
    EXPECT_EQ(a.time, b.time);
  }
  // the median is one of the speeds and splits them in half (independent of both code paths)
  const auto& col = one->bodies()[1];
  std::vector<double> v;
  for (std::size_t i = col.first; i < col.first + col.size(); ++i)
    v.push_back(std::hypot(one->vx[i], one->vy[i], one->vz[i]));
  const double med = rear_ejection(*many, 1, 0.25, 20.).bulk_speed;
  const auto below = std::count_if(v.begin(), v.end(), [&](double x) { return x < med; });
  const auto at_or_below = std::count_if(v.begin(), v.end(), [&](double x) { return x <= med; });
  EXPECT_LE(std::size_t(below), v.size() / 2);
  EXPECT_GT(std::size_t(at_or_below), v.size() / 2);
}

TEST(Decomposition, RunImpactOverRanksEqualsOneRank) {
  ImpactProblem p;
  p.bodies = bodies(200.);
  p.options = options(BondModel::microplastic);
  p.speed = 200.;
  p.end_time = 8e-6;
  p.field_times = {4e-6};
  p.energy_interval = 10;
  const auto a = run_impact(p, prepare);
  ImpactControl ctl;
  ctl.domain = MPI_COMM_WORLD;
  const auto b = run_impact(p, prepare, {}, ctl);
  EXPECT_EQ(a.state_hash, b.state_hash);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.energy_samples, b.energy_samples);
  EXPECT_EQ(a.history_vx, b.history_vx);
  { // bulk-front arrivals, NaN (not reached) included
    const auto &ta = a.section_arrivals.times(), &tb = b.section_arrivals.times();
    ASSERT_EQ(ta.size(), tb.size());
    for (std::size_t k = 0; k < ta.size(); ++k)
      EXPECT_TRUE(ta[k] == tb[k] || (std::isnan(ta[k]) && std::isnan(tb[k]))) << "slab " << k;
    EXPECT_EQ(a.section_fit.speed == b.section_fit.speed ||
                  (std::isnan(a.section_fit.speed) && std::isnan(b.section_fit.speed)),
              true);
  }
  EXPECT_EQ(a.midplane_speed, b.midplane_speed);
  // every node's final speed is gathered on the domain's rank 0 alone (it writes the results)
  EXPECT_EQ(a.final_speed.size(), a.nodes);
  if (world_rank() == 0)
    EXPECT_EQ(a.final_speed, b.final_speed);
  else
    EXPECT_TRUE(b.final_speed.empty());
  EXPECT_EQ(a.final_damage_midplane, b.final_damage_midplane);
  EXPECT_EQ(a.column_damage, b.column_damage);
  EXPECT_GT(a.column_damage, 0.); // the comparison is not of zeros
  EXPECT_EQ(a.spall.pieces, b.spall.pieces);
  EXPECT_EQ(a.spall.mass, b.spall.mass);
  EXPECT_EQ(a.half_bonds, b.half_bonds);
  EXPECT_EQ(a.spall.spalled, b.spall.spalled);
  EXPECT_EQ(a.damage_plane.found, b.damage_plane.found);
  EXPECT_EQ(
      a.damage_plane.opening_speed == b.damage_plane.opening_speed ||
          (std::isnan(a.damage_plane.opening_speed) && std::isnan(b.damage_plane.opening_speed)),
      true);
  EXPECT_EQ(a.momentum_error, b.momentum_error);
  EXPECT_EQ(a.rear_ejection.size(), b.rear_ejection.size());
}

} // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  if (world_rank() != 0) // one rank's report is enough; failures still set the exit status
    delete ::testing::UnitTest::GetInstance()->listeners().Release(
        ::testing::UnitTest::GetInstance()->listeners().default_result_printer());
  const int failed = RUN_ALL_TESTS();
  int any = failed;
  MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return any;
}

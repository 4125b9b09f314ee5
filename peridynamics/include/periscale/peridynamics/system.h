#pragma once
// Bond-based peridynamic bodies on regular lattices, explicit velocity-Verlet dynamics (eq. (29)),
// bond failure, short-range contact, stable time step.
//
// System composes the Lattice (lattice.h: bodies, stencil, recorded set-up changes), the Domain
// (domain.h: the ranks, where each node lives on this rank, the halo, every collective), the
// per-node fields, the derived bond properties (system_setup.cc), the time step
// (system_time_step.cc), contact (system_contact.cc), energies (system_energies.cc) and the
// checkpoint writer (system_checkpoint.cc); the bond laws are bond_models.h's.
//
// Data layout (structure of arrays):
//   nodes    — px,py,pz (current position), vx.., ax.. (acceleration), rx.. (reference position),
//              density, bulk_modulus, yield_strength, critical_stretch, all of length N;
//   bonds    — a fixed lattice stencil per body: bond k of node i joins i and i + offset[k]
//              (no index lists), its state in bond_state[bond_slot(i, k)] (bond_intact,
//              bond_broken, bond_absent: outside the body or a removed node, bond_cut: a pre-cut
//              closed crack, see bond_models.h), and, only when needed, per-bond arrays of the same
//              shape (plastic stretch; stiffness and yield stretch for heterogeneous media;
//              reference length for perturbed nodes).
// Force loop: half-bond kernel (bond_kernel.inc): each bond computed once, its reaction summed
// into the other end in a fixed order, so results are bit-identical for any thread count. The
// bond laws themselves live in bond_models.h. Bond failure is decided from the current
// positions, which both ends see identically.
//
// Domain decomposition (distribute): one system over the ranks of an MPI communicator. After
// finalize every rank holds only the node flags (active, body) for the whole system (replicated,
// 2 B per node), the positions, velocities, reference positions and the property fields
// (density included) for its property window only (positions and velocities also for a few ghost
// nodes: its contact partners beyond the window and the nodes share_nodes asks for; see
// kinematic_slot; any node's reference position: reference_position), and the accelerations and the
// per-bond arrays, bond states included, for its bond window only (see bond_window,
// property_window), and owns one contiguous range of x-slabs (of nodes), balanced by forward-bond
// count over all bodies. A rank integrates only its nodes and runs the kernel on its slabs plus the
// R = max |offset_x| slabs behind them (their bonds into its slabs are recomputed there, bit for
// bit as on their owner, so no reaction is sent back and the summation order stays that of one
// rank). Each step it receives the positions of its halo (R slabs each side; 2R for the state-based
// model, whose dilatation pass reaches one family further) and of its nodes' contact partners
// wherever they are (at each rebuild a rank bins its nodes with the nodes of other ranks within
// reach of its nodes' bounding box, whose owners send their positions; so ejecta and fragments need
// no migration). Everything else is exact on a rank for its own nodes only: velocities of other
// nodes until share_nodes(); accelerations are held for the bond window only (ax); bond
// states and plastic stretch are exact in the owners' rows (gathered_bond_state,
// gathered_plastic_stretch gather them). P ranks give results bit-identical to one rank.
#include "periscale/core/hdf5_io.h"
#include "periscale/core/names.h"
#include "periscale/peridynamics/applied_loads.h"
#include "periscale/peridynamics/boundary_conditions.h"
#include "periscale/peridynamics/contact.h"
#include "periscale/peridynamics/contact_list.h"
#include "periscale/peridynamics/domain.h"
#include "periscale/peridynamics/lattice.h"
#include "periscale/peridynamics/material.h"

#include <mpi.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace periscale::peridynamics {

enum class SurfaceCorrection { none, energy }; // energy method (Madenci & Oterkus 2014)
enum class StiffnessRule { harmonic, arithmetic, geometric };
// Influence function omega(|xi|) of the state-based model (Silling et al. 2007): one (Peridigm's
// "Elastic") or delta / |xi| (LAMMPS peri/lps: 1/|xi|; a constant factor cancels through m).
enum class InfluenceFunction { one, inverse_distance };
inline constexpr NameTable<InfluenceFunction, 2> influence_function_names{
    {{{InfluenceFunction::one, "one"}, {InfluenceFunction::inverse_distance, "inverse_distance"}}}};
inline std::string to_string(InfluenceFunction f) {
  return influence_function_names.name(f);
}
inline InfluenceFunction influence_function_from_string(const std::string& s) {
  return influence_function_names.parse(s, "solver/influence_function");
}
enum class StrengthRule { minimum, arithmetic };
inline constexpr NameTable<SurfaceCorrection, 2> surface_correction_names{
    {{{SurfaceCorrection::none, "none"}, {SurfaceCorrection::energy, "energy"}}}};
inline constexpr NameTable<StiffnessRule, 3> stiffness_rule_names{
    {{{StiffnessRule::harmonic, "harmonic"},
      {StiffnessRule::arithmetic, "arithmetic"},
      {StiffnessRule::geometric, "geometric"}}}};
inline constexpr NameTable<StrengthRule, 2> strength_rule_names{
    {{{StrengthRule::minimum, "minimum"}, {StrengthRule::arithmetic, "arithmetic"}}}};
inline std::string to_string(SurfaceCorrection s) {
  return surface_correction_names.name(s);
}
inline std::string to_string(StiffnessRule r) {
  return stiffness_rule_names.name(r);
}
inline std::string to_string(StrengthRule r) {
  return strength_rule_names.name(r);
}
inline SurfaceCorrection surface_correction_from_string(const std::string& s) {
  return surface_correction_names.parse(s, "discretization/surface_correction");
}
inline StiffnessRule stiffness_rule_from_string(const std::string& s) {
  return stiffness_rule_names.parse(s, "bond_rules/stiffness");
}
// `parameter`: bond_rules/critical_stretch or bond_rules/yield (one rule type, two parameters).
inline StrengthRule strength_rule_from_string(const std::string& s, const std::string& parameter) {
  return strength_rule_names.parse(s, parameter);
}

struct ContactParameters {
  bool enabled = true;
  // Short-range repulsion between any two nodes closer than d_ij = min(distance_factor *
  // |X_i - X_j|, max_distance_factor * spacing) (reference positions X), with force density
  // contact_factor * c_ij * V_j * (d_ij - r) / delta along the line of centres
  // (Silling & Askari 2005, Sec. 6; LAMMPS pair peri/pmb: factors 0.9, 1.35, 15).
  double distance_factor = 0.9;
  double max_distance_factor = 1.35;
  double contact_factor = 15.;
  double skin_factor = 0.3; // Verlet skin [spacing]; list rebuilt after skin/2 of motion
  // Time-step bound of the contact (ours, documented in docs/peridynamics.md): at the largest
  // initial node speed v, a node travels at most this fraction of the smallest contact
  // distance d_min = min(distance_factor, max_distance_factor) h per step: dt <= f d_min / v.
  double max_travel_fraction = 0.2;
};

struct SolverOptions {
  double spacing = 0.5e-3;    // lattice spacing h [m]
  double horizon_factor = 3.; // delta = horizon_factor * h
  BondModel bond_model = BondModel::microplastic;
  InfluenceFunction influence_function = InfluenceFunction::one; // state-based (lps) only
  // Bond-based only: c(|xi|) = c a (delta / |xi|)^alpha, alpha this exponent, a keeping the
  // lattice's bulk modulus (micromodulus_profile, lattice.h); 0: the constant micromodulus of
  // the paper. The effective nonlocal model (effective_model.h) fits it.
  double micromodulus_exponent = 0.;
  PartialVolume partial_volume = PartialVolume::linear;
  SurfaceCorrection surface_correction = SurfaceCorrection::none;
  StiffnessRule stiffness_rule = StiffnessRule::harmonic;
  StrengthRule critical_stretch_rule = StrengthRule::minimum;
  StrengthRule yield_rule = StrengthRule::minimum;
  ContactParameters contact;
  double safety_factor = 0.8; // dt = S * min_i dt_i (Silling & Askari 2005)
  double max_speed = 1e5;     // [m/s] a node faster than this stops the run
  void validate() const;
};

// The instruction set the bond kernel runs with in this process ("generic", "avx2" or
// "avx512"): the best this CPU supports, or PERISCALE_KERNEL_ISA from the environment.
std::string active_kernel_isa();

struct Energies {
  double kinetic = 0., elastic = 0., contact = 0.;
  // work the boundary conditions have done on the system since t = 0 [J] (0 without any): the
  // balance total() - initial total = boundary_work - dissipation
  double boundary_work = 0.;
  double total() const { return kinetic + elastic + contact; }
};

// The older of the two checkpoint generations System keeps (see write_checkpoint).
std::string previous_checkpoint_path(const std::string& checkpoint_path);

class System {
public:
  System(const std::vector<BodySpec>& bodies, const SolverOptions& options);

  // ---- set-up (before finalize) ------------------------------------------------------------
  // Per-node property fields, initialised from each body's material; edit freely (random
  // fields), then call finalize(). After finalize() under distribute() they hold only this
  // rank's property_window(), node i at [i - property_window()[0]] (one rank: every node, at
  // [i]); node_mass(i) reads density there (the measurements sum each rank's own nodes).
  std::vector<double> density, bulk_modulus, yield_strength, critical_stretch;
  // G [Pa], used by the state-based model only (bond-based: nu = 1/4, K alone).
  std::vector<double> shear_modulus;
  // Perturb reference (and current) positions: uniform in [-a, a]^3 per node, a = amplitude
  // * spacing (the bond family stays that of the lattice). Reproducible from the seed: node i's
  // displacement depends only on (seed, i). body >= 0: only that body's nodes move.
  // Before any break_bonds_* (which are applied at finalize, to the reference positions then).
  // Recorded as well, so that any node's reference position can be recomputed
  // (reference_position) where a rank does not hold it.
  void perturb_reference_positions(double amplitude_fraction, std::uint64_t seed, int body = -1);
  // The next three change bonds: recorded here, applied (in call order) when finalize allocates
  // the bond states, so that a distributed run never holds every node's.
  void remove_node(std::size_t i); // the node and all its bonds are gone
  // Break every bond whose reference segment crosses the plane (point, normal); returns count.
  std::size_t break_bonds_crossing_plane(const std::array<double, 3>& point,
                                         const std::array<double, 3>& normal);
  // mark: bond_broken (open: contact only) or bond_cut (closed crack: carries compression).
  // A joint of finite thickness: with s the signed distance of a reference position from the
  // plane, break every intact bond that touches the slab |s| < thickness/2 or crosses it (ends
  // on opposite sides). thickness 0 is the plane itself. Only bonds of `body` (>= 0) or of all
  // bodies (-1); with an extent (a thin box: a rectangular crack) only bonds that meet the plane
  // inside it. Returns the number of half-bonds broken.
  std::size_t break_bonds_through_slab(const std::array<double, 3>& point,
                                       const std::array<double, 3>& normal, double thickness,
                                       int body = -1, std::uint8_t mark = 1 /*bond_broken*/,
                                       const Shape* extent = nullptr);
  // A prescribed velocity or displacement (or a fixed support) on the nodes of a region
  // (boundary_conditions.h); selected and checked at finalize: a condition whose region holds
  // no node, or two conditions on one node, is an error.
  void add_boundary(const PrescribedMotion& condition);
  // A traction or body force with a time function on the nodes of a region (applied_loads.h);
  // selected at finalize (a region that holds no node is an error).
  void add_load(const AppliedLoad& load);
  void finalize();

  // ---- domain decomposition ------------------------------------------------------------------
  // Spread this system over the ranks of comm (every rank builds the same system, calls this
  // before finalize, then steps in lockstep). A communicator of one rank changes nothing.
  void distribute(MPI_Comm comm);
  int rank() const { return domain_.rank(); }
  MPI_Comm communicator() const { return domain_.communicator(); } // MPI_COMM_NULL on one rank
  int ranks() const { return domain_.ranks(); }
  // the ranks' collective operations (domain.h): what measurements over the ranks call
  const Domain& domain() const { return domain_; }
  // [first, last) node range this rank integrates (all nodes on one rank)
  std::array<std::size_t, 2> owned_nodes() const {
    return {domain_.own_begin(), domain_.own_end()};
  }
  // share_nodes(list): the owners' current positions and velocities of the listed nodes on every
  // rank (tracers, every step; collective). A listed node outside this rank's property window
  // becomes a ghost (kinematic_slot) and stays one. gathered_kinematics(): px, py, pz, vx, vy,
  // vz of every node, indexed by node, on every rank (collective; nothing in the library needs
  // it: every measurement, checkpoint and snapshot works on each rank's own nodes; tests compare
  // whole states with it).
  void share_nodes(const std::vector<std::size_t>& nodes);
  std::array<std::vector<double>, 6> gathered_kinematics() const;
  // bond_state holds this rank's rows (false only before finalize)
  bool bond_states_allocated() const { return !bond_state_deferred_; }

  // ---- dynamics ------------------------------------------------------------------------------
  void step(); // one velocity-Verlet step of dt()
  double dt() const { return dt_; }
  // Use a smaller step than S * stable (e.g. to land exactly on an end time); refuses a step
  // above the stable one or after stepping began.
  void set_time_step(double dt);
  double stable_time_step() const { return dt_stable_; } // min_i dt_i before the safety factor
  // The contact travel bound (inf when nothing moves); dt() = min(S * stable, this).
  double kinematic_time_step() const { return dt_kinematic_; }
  // Contact partners per node assumed in the stable step: the lattice neighbours within the
  // largest contact distance (6 for a cubic lattice and max_distance_factor 1.35).
  std::size_t contact_partners_in_time_step() const { return contact_partners_dt_; }
  // Every node's stable step before the safety factor (after finalize(), on one rank only: it
  // reads every node's bonds; finalize itself computes the rank's own nodes' and the minimum
  // over the ranks)
  std::vector<double> node_stable_time_steps() const;
  std::size_t steps_done() const { return step_; }
  double time() const { return time_; }
  void compute_forces(); // accelerations from the current positions

  // ---- measurements --------------------------------------------------------------------------
  std::size_t size() const { return lattice_.size(); } // nodes
  // Index of bond k of node i in the per-bond arrays (per-offset rows: k * N + i).
  std::size_t slot(std::size_t i, std::size_t k) const { return k * size() + i; }
  std::size_t stencil_size() const { return lattice_.stencil().size(); }
  // The next three are collective under distribute() (each rank computes its own nodes, the
  // results are gathered and summed in the order of one rank).
  std::size_t half_bonds() const;     // intact + broken bonds counted from both ends
  std::vector<double> damage() const; // broken / (intact + broken) per node
  Energies energies() const;
  // Per boundary condition (in add_boundary order), the force it applied on the body over the
  // last step [N], summed over its nodes in node order (collective).
  std::vector<std::array<double, 3>> boundary_reactions() const;
  // Work of all boundary conditions since t = 0 [J] (collective): prescribed motions and loads.
  double boundary_work() const;
  const Loads& loads() const { return loads_; }
  // per load: its number of nodes (collective)
  std::vector<std::size_t> load_node_counts() const;
  const Boundaries& boundaries() const { return boundaries_; }
  // per boundary condition: its number of nodes (collective)
  std::vector<std::size_t> boundary_node_counts() const;
  // damage() of the nodes this rank owns only, node i at [i - owned_nodes()[0]] (not
  // collective, nothing gathered; every node on one rank)
  std::vector<double> owned_damage() const;
  // (per node: on the nodes this rank owns; every node on one rank)
  double elastic_energy_density(std::size_t i) const; // [J/m^3] at node i
  // State-based model (after finalize): weighted volume m [m^5 for omega = 1] of node i's
  // initial family, and its dilatation theta over the bonds that carry force in the current
  // state and positions (computed, not cached).
  std::array<double, 2> weighted_volume_and_dilatation(std::size_t i) const;
  std::array<double, 3> momentum() const; // collective (a running sum passed along the ranks)
  // Sums acc[0 .. n) over every node in index order: add(acc) adds this rank's own nodes in
  // index order, and under distribute() the running sums are passed along the ranks in rank
  // order, so the result (on every rank) is the one-rank sum bit for bit. Collective.
  template <class F> void sum_along_ranks(double* acc, int n, F&& add) const {
    domain_.sum_along_ranks(acc, n, std::forward<F>(add));
  }
  double node_mass(std::size_t i) const { return density[i - domain_.property_lo()] * volume_; }
  int body_of(std::size_t i) const { return lattice_.body_of(i); }
  bool active(std::size_t i) const { return lattice_.active(i); }
  const Lattice& lattice() const { return lattice_; }
  const std::vector<BodyLattice>& bodies() const { return lattice_.bodies(); }
  const Stencil& stencil() const { return lattice_.stencil(); }
  const SolverOptions& options() const { return opt_; }
  double horizon() const { return delta_; }
  double node_volume() const { return volume_; }
  std::size_t contact_pairs() const { return contact_.pairs(); } // of this rank's nodes
  std::size_t contact_rebuilds() const { return contact_.rebuilds; }
  // Long-wave speed the discretization predicts along x for an interior node: sqrt(C11 / rho),
  // bond-based C11 = 1/2 sum_k c beta V xi_x^4 / |xi|^3; state-based (lps) C11 = K + 15 G / m
  // sum_k omega beta V (xi_x^2 / |xi| - |xi| / 3)^2 (uniaxial strain; the lattice's m). Lattice
  // sums over the stencil.
  double predicted_wave_speed(std::size_t body = 0) const;
  // Index of the active node nearest to a point (reference configuration).
  std::size_t nearest_node(const std::array<double, 3>& p) const;
  // Reference position of any node on any rank [m]: from rx, ry, rz where this rank holds it
  // (its property window), else recomputed from the lattice and the recorded perturbations by
  // the same expressions, so bit for bit the value its owner holds.
  std::array<double, 3> reference_position(std::size_t i) const {
    if (!domain_.in_property_window(i)) return lattice_.reference_position(i);
    const std::size_t w = i - domain_.property_lo();
    return {rx[w], ry[w], rz[w]};
  }

  // ---- state (SoA) ---------------------------------------------------------------------------
  // Positions and velocities (px .. vz) and reference positions (rx .. rz) of every node, node i
  // at [i], on one rank and before finalize(); after finalize() under distribute() of this
  // rank's property window, node i at [i - property_window()[0]], and px .. vz then of the
  // ghosts behind it (kinematic_slot(i) says where any node held here is; any node's reference
  // position: reference_position). Exact for the rank's own nodes; the halo and contact
  // partners' positions are its owners' of this step, shared nodes' as of the last share_nodes.
  // Accelerations (allocated by finalize()) of every node on one rank, under distribute() of
  // this rank's bond window only, node i at [i - bond_window()[0]] (exact on its own nodes).
  std::vector<double> px, py, pz, vx, vy, vz, ax, ay, az, rx, ry, rz;
  // Index of node i in px .. vz: i - property_window()[0] in the window (every node on one
  // rank), else its ghost slot; a node this rank does not hold is a logic_error.
  std::size_t kinematic_slot(std::size_t i) const { return domain_.slot(i); }
  std::array<double, 3> position(std::size_t i) const {
    const std::size_t s = kinematic_slot(i);
    return {px[s], py[s], pz[s]};
  }
  std::array<double, 3> velocity(std::size_t i) const {
    const std::size_t s = kinematic_slot(i);
    return {vx[s], vy[s], vz[s]};
  }
  std::size_t ghost_nodes() const { return domain_.ghosts().size(); }
  // K rows over this rank's bond window (bond_slot(i, k)): on one rank the window is every node
  // and bond_slot = slot. gathered_bond_state(): K * N at slot(i, k). Empty before finalize: the
  // set-up steps that change bonds (remove_node, break_bonds_*) are recorded and applied when
  // finalize allocates the rows (a distributed run never holds every node's bond states).
  std::vector<std::uint8_t> bond_state;
  // Microplastic only: one value per bond, not per direction (the kernel computes each bond once
  // and both ends share it): K / 2 rows over this rank's bond window, bond (i, k) at
  // pair_slot(i, k). gathered_plastic_stretch(): K / 2 rows of N, bond (i, k) of forward offset
  // k >= K / 2 at (k - K / 2) * N + i.
  std::vector<double> plastic_stretch;
  // Slot of bond k of node i in the once-per-bond arrays (plastic_stretch, and the heterogeneous
  // stiffness and yield stretch): row k - K / 2 at node i for a forward offset (k >= K / 2),
  // else the same bond seen from its other end j (row K / 2 - 1 - k at node j). Node i of a
  // forward offset, or its neighbour j, must be in the bond window (every node on one rank;
  // under distribute() the bonds of the rank's own nodes are).
  std::size_t pair_slot(std::size_t i, std::size_t k) const {
    const std::size_t H = lattice_.stencil().size() / 2;
    return k >= H ? bond_slot(i, k - H) : bond_slot(lattice_.neighbour(i, k), H - 1 - k);
  }
  // Per-bond arrays (bond states and the reference lengths of perturbed lattices: K rows; plastic
  // stretch, and the stiffness and yield stretch of heterogeneous lattices: K / 2 rows, one per
  // bond, at pair_slot) are held only for the nodes of
  // [bond_window()[0], bond_window()[1]): under distribute() the slabs this rank computes and
  // the R slabs behind and ahead of them, so that their memory falls as 1/P; every node on one
  // rank. Entry (i, k) at bond_slot(i, k), or pair_slot(i, k), for i in the window.
  std::array<std::size_t, 2> bond_window() const {
    return {domain_.bond_lo(), domain_.bond_lo() + domain_.bond_stride()};
  }
  // The nodes whose properties (bulk_modulus, yield_strength, critical_stretch, shear_modulus,
  // and the micromodulus) and reference positions this rank keeps after finalize(): the bond
  // window and the R slabs beyond it each side (the far ends of the bonds the state-based
  // dilatation pass reads and the bond window's bonds end in); every node on one rank and
  // before finalize().
  std::array<std::size_t, 2> property_window() const {
    return {domain_.property_lo(), domain_.property_lo() + domain_.property_stride()};
  }
  std::size_t bond_slot(std::size_t i, std::size_t k) const { return domain_.bond_slot(i, k); }
  // collective under distribute(); each row exact in its owners' columns
  std::vector<double> gathered_plastic_stretch() const;
  std::vector<std::uint8_t> gathered_bond_state() const;

  // Checkpoint: everything the dynamics depends on; restart continues bit-identically.
  // `extra` may add the caller's own datasets (e.g. tracer histories) to the same file, so that
  // one atomic rename commits all of it.
  // Under distribute(): collective, nothing gathered first. Every rank writes the columns of
  // the nodes it owns with parallel HDF5 (MPI-IO); then rank 0 alone adds the attributes and
  // calls extra, and renames the file into place. The file is the same on any rank count
  // (attribute written_by_ranks says how many wrote it) and restarts on any rank count. One
  // rank with MPI initialized writes the same way (MPI_COMM_SELF); without MPI the file is
  // built in memory and written with one write(2).
  void write_checkpoint(const std::string& path, const std::string& setup_signature,
                        const std::function<void(h5::File&)>& extra = {}) const;
  // The file stores a checksum of its state (attribute state_checksum) and the kernel that
  // computed it (kernel_isa); a file whose state does not match its checksum (a NaN or a scaled
  // value written into it) or that another kernel wrote (resuming would match neither kernel's
  // clean run bit for bit) is unusable, with a warning that says why.
  // Two generations are kept (path and path.previous). Reads path, or path.previous when path is
  // missing, truncated or inconsistent (with a warning on stderr); returns false (and changes
  // nothing) when neither is usable or both belong to another set-up. `extra` is called after
  // the system's data are read and checked, before they are applied: it must leave the
  // caller's state unchanged when it throws.
  bool read_checkpoint(const std::string& path, const std::string& setup_signature,
                       const std::function<void(const h5::File&)>& extra = {});
  // FNV-1a hash of positions, velocities and bond states (for bit-identity checks); collective
  // under distribute(), from each rank's own nodes (the same value on every rank count).
  std::uint64_t state_hash() const;

private:
  SolverOptions opt_;
  // the bodies, stencil, node flags and recorded set-up changes (lattice.h)
  Lattice lattice_;
  std::vector<std::uint8_t> has_cut_; // per body: any bond_cut (kernel variant)
  double delta_ = 0., volume_ = 0., dt_ = 0., dt_stable_ = 0., dt_kinematic_ = 0., time_ = 0.;
  std::size_t contact_partners_dt_ = 0;
  std::size_t step_ = 0;
  bool finalized_ = false, uniform_ = true;
  // the bond window (domain.h: where the nodes live on this rank)
  void set_bond_window();
  // finalize, distributed: chooses the property window and cuts the caller's per-node fields
  // (properties, reference and current positions, velocities) to it, before the micromodulus
  // and the surface factors are computed (over the window only)
  void keep_property_window();
  // finalize, step by step: every node's properties valid; the rank's slabs, bond and property
  // windows (the property fields cut to it); micromodulus, surface factors, uniformity and the
  // weighted volumes; the stable, travel-bound and actual time step; the halo, accelerations,
  // bond states and kernel buffers of the window; the derived per-bond arrays
  void validate_node_properties() const;
  void choose_slabs_and_windows();
  void derive_node_properties();
  void choose_time_step();
  void allocate_window_state();
  void derive_bond_properties();
  std::vector<double> bond_length_; // perturbed reference lengths
  // heterogeneous stiffness c beta V (incl. corrections) and yield stretch: once per bond, at
  // pair_slot (symmetric in i and j)
  std::vector<double> bond_c_, bond_sy_;
  // per node over the property window (energy method only; else empty: 1)
  std::vector<double> surface_factor_;
  double surface_factor(std::size_t i) const {
    return surface_factor_.empty() ? 1. : surface_factor_[i - domain_.property_lo()];
  }
  std::vector<double> micromodulus_; // over the property window (index i - domain_.property_lo())
  double largest_micromodulus_ = 0.; // of every active node (finalize)
  double node_micromodulus(std::size_t i) const { return micromodulus_[i - domain_.property_lo()]; }
  std::vector<double> inv_density_; // 1 / rho over the bond window (index i - domain_.bond_lo())
  // state-based (lps) per-node scratch of the kernel: m, theta, (3K - 5G) theta / m, 15 G / m;
  // over the bond window (index i - domain_.bond_lo(); finalize computes m over it only)
  std::vector<double> weighted_volume_, dilatation_, lps_a_, lps_b_;
  std::vector<double> reaction_; // half-bond kernel: reactions for slabs ahead (bond window)
  std::size_t reaction_slabs_ = 0;
  // contact of this rank's nodes: the Verlet list, pair stiffnesses and slots (contact.h)
  Contact contact_;
  Boundaries boundaries_;
  Loads loads_;
  void select_load_nodes(); // finalize: this rank's loaded nodes, checked
  std::vector<double> load_work_rows(std::size_t b, std::size_t n) const;
  bool stepping_ = false;       // compute_forces inside step(): the forces are those of t + dt
  void select_boundary_nodes(); // finalize: this rank's constrained nodes, checked
  Boundaries::Arrays boundary_arrays();
  // the work per component of nodes b .. b + n - 1 (3 rows of n; checkpoints)
  std::vector<double> boundary_work_rows(std::size_t b, std::size_t n) const;
  OwnNodes own_nodes() const; // the own nodes' positions and flags (Contact's view)
  // domain decomposition: the ranks, where each node lives on this rank, the halo (domain.h)
  Domain domain_;
  int owner_of(std::size_t node) const { return domain_.owner_of(node); }
  void build_exchange();     // halo + contact partners (after each contact-list build)
  void exchange_positions(); // per step
  bool distributed() const { return domain_.distributed(); }
  void decompose();
  // K rows of the bond window, gathered: K * N at k * N + i
  template <class T>
  std::vector<T> gathered_rows(const std::vector<T>& window, std::size_t K) const;
  void require_bond_states(const char* what) const; // allocated (not deferred)
  void write_checkpoint_file(const std::string& path, const std::string& sig,
                             const std::function<void(h5::File&)>& extra) const;
  // FNV-1a over byte rows, each rank continuing the hash over its part of a row in rank order
  // (collective under distribute(); the one-rank value on any rank count).
  std::uint64_t
  hash_rows(const std::vector<std::pair<const std::uint8_t*, std::size_t>>& rows) const;
  // The checksum a checkpoint stores of its state: positions and velocities of the own nodes
  // (kin[a] points at the first own node), bond states and plastic stretch (null: none) laid
  // out as the bond window. Collective under distribute(); the same on any rank count.
  std::uint64_t checkpoint_checksum(const double* const kin[6], const std::uint8_t* bonds,
                                    const double* plastic) const;
  std::string state_checksum_text() const; // of the current state, as hex (collective)
  void write_checkpoint_collective(const std::string& path, const std::string& sig,
                                   const std::function<void(h5::File&)>& extra,
                                   MPI_Comm comm) const;

  // f(i, k, j) for every bond that exists (intact or broken) of the nodes i in [lo, hi), node
  // by node, k ascending.
  template <class F>
  void for_each_present_bond(F&& f, std::size_t lo = 0, std::size_t hi = SIZE_MAX) const {
    const std::size_t K = lattice_.stencil().size();
    for (const auto& b : lattice_.bodies())
      for (std::size_t i = std::max(lo, b.first); i < std::min(hi, b.first + b.size()); ++i)
        for (std::size_t k = 0; k < K; ++k)
          if (setup_state(i, k) != 2) f(i, k, std::size_t(std::int64_t(i) + b.linear_offset[k]));
  }
  // Bond states before they are allocated (finalize allocates them: every node's on one rank,
  // the window's under distribute()): the lattice's with the set-up changes applied in call
  // order. A removed node makes its bonds absent both ways; a joint (recorded in the lattice)
  // marks the bonds it separates that are intact until then.
  bool bond_state_deferred_ = false;
  // state of bond k of node i with the set-up changes (the lattice's record)
  std::uint8_t recorded_bond_state(std::size_t i, std::size_t k) const {
    return lattice_.recorded_state(i, k, [this](std::size_t n) { return reference_position(n); });
  }
  void materialize_bond_state();
  std::uint8_t setup_state(std::size_t i, std::size_t k) const {
    return bond_state_deferred_ ? recorded_bond_state(i, k) : bond_state[bond_slot(i, k)];
  }
  void build_contact_list();
  // under distribute(): the candidate nodes; remote_micromodulus gets (node, c) of those that
  // came from other ranks, ascending by node (their contact springs' stiffness)
  // and remote_position their current positions (3 per candidate from another rank, in
  // candidate order)
  std::vector<std::uint32_t>
  contact_candidates(std::vector<std::pair<std::uint32_t, double>>& remote_micromodulus,
                     std::vector<double>& remote_position);
  bool contact_list_stale() const;
  void compute_bond_forces();
  void compute_contact_forces();
  void check_state() const;
  template <BondModel M> double energy_density(std::size_t i) const;
  template <BondModel M>
  double bond_energy(std::size_t i, std::size_t k, double r, std::uint8_t state, double cb,
                     double syb) const;
  template <BondModel M>
  void node_energies(double* kinetic, double* elastic,
                     double* contact) const; // owned: [i - domain_.own_begin()]
  double lps_energy_density(std::size_t i) const;
  template <class F> void for_each_lps_bond(std::size_t i, F&& f) const;
  double influence(double reference_length) const;
  // the state-based bond weight w = omega beta V of stencil entry k (StateLaw)
  double lps_bond_weight(double reference_length, std::size_t k) const;
  void add_lps_stiffness_bound(std::size_t lo, std::size_t hi, std::vector<double>& sum) const;
  // per-node stable steps of nodes [lo, hi) (at [i - lo]; node_stable_time_steps: every node)
  std::vector<double> stable_time_steps(std::size_t lo, std::size_t hi) const;
  std::size_t contact_partner_count() const;
  double bond_reference_length(std::size_t i, std::size_t k) const;
  double pair_stiffness(double ci, double cj) const;
  double pair_strength(double a, double b, StrengthRule r) const;
};

} // namespace periscale::peridynamics

#pragma once
// The set-up of a peridynamic system: its bodies on one regular lattice (each a box of n[0] x
// n[1] x n[2] nodes, numbered body after body, x slowest; a body of another shape is the box
// that bounds it with the nodes outside the shape removed), the bond stencil of the horizon, and
// the set-up changes recorded before the bond states exist (removed nodes, the perturbations of
// the reference positions, the joints). Everything here is the same on every rank and small
// (2 B per node plus the records), so any rank can answer for any node: its body, whether it is
// active, its reference position (the lattice's, then each perturbation in call order) and the
// state a bond of it has before the dynamics starts. System (system.h) composes it with the
// Domain, the per-node fields and the dynamics.
#include "periscale/core/names.h"
#include "periscale/peridynamics/bond_models.h"
#include "periscale/peridynamics/material.h"
#include "periscale/peridynamics/shape.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace periscale::peridynamics {

struct BodySpec {
  std::string name = "body";
  Material material;
  std::array<double, 3> corner{0., 0., 0.};     // min corner of the body's box [m]
  std::array<double, 3> size{1e-2, 1e-2, 1e-2}; // edge lengths [m]; n = round(size / spacing)
  std::array<double, 3> velocity{0., 0., 0.};   // initial velocity [m/s]
  // Any other shape (shape.h): the body's box is then the shape's bounding box (corner and size
  // are set from it) and only its lattice nodes inside the shape are present.
  std::optional<Shape> shape = std::nullopt;
};

enum class PartialVolume { none, linear }; // linear: Parks et al. 2008 (LAMMPS PERI)
inline constexpr NameTable<PartialVolume, 2> partial_volume_names{
    {{{PartialVolume::none, "none"}, {PartialVolume::linear, "linear"}}}};
inline std::string to_string(PartialVolume p) {
  return partial_volume_names.name(p);
}
inline PartialVolume partial_volume_from_string(const std::string& s) {
  return partial_volume_names.parse(s, "discretization/partial_volume");
}

struct Stencil {
  std::vector<std::array<int, 3>> offset; // lattice offsets with 0 < |offset| h <= delta
  std::vector<double> length;             // |offset| h [m]
  std::vector<double> volume_factor;      // partial-volume factor beta in (0, 1]
  // Bond-based models: the micromodulus profile c(|xi|) = c g_k (exactly 1 for the constant
  // micromodulus, set_micromodulus_exponent).
  std::vector<double> micromodulus_factor;
  std::size_t size() const { return offset.size(); }
};
// The profile g_k = a (delta / |xi_k|)^alpha of a stencil, a such that sum_k beta_k g_k |xi_k| =
// sum_k beta_k |xi_k|: the lattice's energy under an isotropic dilatation, and so its bulk
// modulus, is that of the constant micromodulus (Silling & Askari 2005, eq. 10); alpha moves
// stiffness between near and far bonds, which changes only the dispersion of waves. alpha = 0:
// g_k = 1 exactly.
std::vector<double> micromodulus_profile(const Stencil& s, double horizon, double alpha);

// The long-wave expansion of the linearized bond-based lattice for a longitudinal plane wave
// along x (an interior node, every bond present): rho omega^2 = sum_k c g_k beta_k V xi_x^2 /
// |xi|^3 (1 - cos(k xi_x)) = C11 k^2 - D k^4 + O(k^6), with C11 = sum c g beta V xi_x^4 /
// (2 |xi|^3) and D = sum c g beta V xi_x^6 / (24 |xi|^3). The phase speed falls as
// c(k)^2 = C11 / rho (1 - l^2 k^2): l = sqrt(D / C11) is the model's strain-gradient length
// (the first nonlocal correction, paper eq. (28)); it depends on the profile, not on c.
struct LongWaveExpansion {
  double C11 = 0., D = 0.;                                                      // [Pa], [Pa m^2]
  double gradient_length() const { return C11 > 0. ? std::sqrt(D / C11) : 0.; } // [m]
};
LongWaveExpansion long_wave_expansion(const Stencil& s, double spacing, double horizon,
                                      double micromodulus_exponent, double micromodulus);
Stencil make_stencil(double spacing, double horizon_factor, PartialVolume pv);

struct BodyLattice {
  std::string name;
  Material material;
  std::size_t first = 0; // index of the body's first node
  std::array<std::size_t, 3> n{1, 1, 1};
  std::array<double, 3> origin{};          // position of node (0,0,0) [m]
  std::vector<std::int64_t> linear_offset; // per stencil entry: index offset in this body
  std::size_t size() const { return n[0] * n[1] * n[2]; }
};

// A joint recorded before the bond states exist (System::break_bonds_through_slab).
struct SetupCut {
  std::array<double, 3> point, normal; // normal unit for a slab, as given for a plane
  double half = 0.;                    // half thickness [m]; 0: the plane test
  int body = -1;                       // -1: every body
  std::uint8_t mark = bond_broken;     // or bond_cut
  // a bounded crack (a rectangle: a thin box): only bonds that cross the plane inside it
  std::optional<Shape> extent = std::nullopt;
};

// A perturb_reference_positions call, recorded so that any node's reference position can be
// recomputed where a rank does not hold it.
struct NodePerturbation {
  double amplitude = 0.; // [m]
  std::uint64_t seed = 0;
  int body = -1; // -1: every body
};

// Bodies may share space (a sphere in another body's hole, an inclusion in a cavity): each fills
// its own lattice box, the boxes may overlap, but the present nodes of two bodies (those inside
// their shapes) must lie at least 0.99 h apart, as facing nodes of neighbouring boxes do. The
// first body (in order) whose nodes come closer to an earlier one's: {that body, the earlier
// one, the distance [m]}; none: nullopt. Costs a look at the nodes where the boxes overlap.
struct BodyClash {
  std::size_t body = 0, other = 0;
  double distance = 0.; // [m]
};
std::optional<BodyClash> bodies_too_close(const std::vector<BodySpec>& specs, double h);

class Lattice {
public:
  // The bodies' boxes must not overlap; sizes are rounded to whole spacings. A body with a shape
  // fills its bounding box and keeps the nodes inside the shape (at least one).
  Lattice(const std::vector<BodySpec>& bodies, double spacing, double horizon_factor,
          PartialVolume partial_volume);

  std::size_t size() const { return active_.size(); } // nodes
  double spacing() const { return spacing_; }         // h [m]
  double horizon() const { return horizon_; }         // delta [m]
  double node_volume() const { return spacing_ * spacing_ * spacing_; }
  const Stencil& stencil() const { return stencil_; }
  // the bond-based micromodulus profile (SolverOptions::micromodulus_exponent)
  void set_micromodulus_exponent(double alpha) {
    stencil_.micromodulus_factor = micromodulus_profile(stencil_, horizon_, alpha);
  }
  const std::vector<BodyLattice>& bodies() const { return bodies_; }

  // per node: the body index (-1 outside the lattice) and whether it is present
  int body_of(std::size_t i) const { return i < size() ? int(node_body_[i]) : -1; }
  std::size_t body_index(std::size_t i) const { return node_body_[i]; } // unchecked
  bool active(std::size_t i) const { return active_[i] != 0; }
  const std::uint8_t* active_flags() const { return active_.data(); }
  const std::uint8_t* body_flags() const { return node_body_.data(); }
  // per body: first node, and n[0..2] (three per body), for the contact search
  const std::vector<std::size_t>& body_first() const { return body_first_; }
  const std::vector<std::size_t>& body_n() const { return body_n_; }
  // the other end of bond k of node i (the bond must exist in the lattice)
  std::size_t neighbour(std::size_t i, std::size_t k) const {
    return std::size_t(std::int64_t(i) + bodies_[node_body_[i]].linear_offset[k]);
  }

  void remove_node(std::size_t i) { active_[i] = 0; } // (range checked by the caller)

  // ---- reference positions -------------------------------------------------------------------
  // node i's position on the lattice [m] (before any perturbation)
  std::array<double, 3> lattice_position(std::size_t i) const;
  // Records a perturbation (uniform in [-amplitude, amplitude]^3 per node, from the node's own
  // stream of the seed) and adds it to (x, y, z), node i at [i], for the nodes it moves.
  void perturb(double amplitude, std::uint64_t seed, int body, double* x, double* y, double* z);
  // the lattice position plus every recorded perturbation in call order: bit for bit the value
  // perturb left in the caller's arrays
  std::array<double, 3> reference_position(std::size_t i) const;
  bool perturbed() const { return perturbed_; }
  // bound on |reference - lattice position| [m]: sqrt(3) times the amplitudes, summed
  double max_perturbation() const { return max_perturbation_; }
  bool has_perturbations() const { return !perturbations_.empty(); }

  // ---- bond states before they are allocated -----------------------------------------------
  void add_cut(const SetupCut& cut) { cuts_.push_back(cut); }
  bool has_cuts() const { return !cuts_.empty(); }
  // whether the bond between reference positions ri and rj touches or crosses the cut's slab
  static bool separates(const SetupCut& c, const std::array<double, 3>& ri,
                        const std::array<double, 3>& rj);
  // the lattice's state of bond k of node (c[0], c[1], c[2]) of body b: absent where the stencil
  // leaves the body, else intact
  std::uint8_t stencil_state(const BodyLattice& b, const long c[3], std::size_t k) const;
  // State of the lattice-intact bond (i, j) of body bi after the set-up changes: absent with a
  // removed end, else the mark of the first recorded cut (of its body or of all) that separates
  // it, else intact. ref(node) gives reference positions (the holder's values, which equal
  // reference_position's).
  template <class Ref>
  std::uint8_t changed_state(std::size_t bi, std::size_t i, std::size_t j, const Ref& ref) const {
    if (!active_[i] || !active_[j]) return bond_absent;
    if (cuts_.empty()) return bond_intact;
    const auto ri = ref(i), rj = ref(j);
    for (const auto& c : cuts_)
      if ((c.body < 0 || std::size_t(c.body) == bi) && separates(c, ri, rj)) return c.mark;
    return bond_intact;
  }
  // state of bond k of node i with every set-up change applied
  template <class Ref>
  std::uint8_t recorded_state(std::size_t i, std::size_t k, const Ref& ref) const {
    const std::size_t bi = node_body_[i];
    const BodyLattice& b = bodies_[bi];
    const std::size_t q = i - b.first, nz = b.n[2], ny = b.n[1];
    const long c[3] = {long(q / (ny * nz)), long((q / nz) % ny), long(q % nz)};
    if (stencil_state(b, c, k) == bond_absent) return bond_absent;
    return changed_state(bi, i, std::size_t(std::int64_t(i) + b.linear_offset[k]), ref);
  }

private:
  double spacing_ = 0., horizon_ = 0.;
  Stencil stencil_;
  std::vector<BodyLattice> bodies_;
  std::vector<std::uint8_t> active_;             // per node: 0 once removed
  std::vector<std::uint8_t> node_body_;          // per node: body index
  std::vector<std::size_t> body_first_, body_n_; // per body: first node, n[0..2]
  std::vector<NodePerturbation> perturbations_;  // in call order
  bool perturbed_ = false;
  double max_perturbation_ = 0.;
  std::vector<SetupCut> cuts_; // in call order
};

} // namespace periscale::peridynamics

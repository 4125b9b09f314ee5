#pragma once
// Heterogeneous media for stochastic peridynamics (paper Sec. 5.2, Fig. 11, Sec. 6): per-node
// property fields drawn from `randomfields` (any correlation model and marginal, correlated or
// independent per node, or read from an HDF5 array on the body's lattice), perturbed node
// locations, and planar joints. A realization is fixed by (seed, realization index) alone, so
// realization r is the same whichever MPI rank or thread count draws it.
#include "periscale/peridynamics/system.h"

#include "periscale/randomfields/circulant_embedding.h"
#include "periscale/randomfields/marginal.h"

#include <memory>
#include <string>
#include <vector>

namespace periscale::peridynamics {

// shear_modulus is read only by the state-based model (BondModel::lps). Appended last: the
// random stream of a field is keyed by the property's index, so existing keys stay the same.
enum class NodeProperty { density, bulk_modulus, yield_strength, critical_stretch, shear_modulus };
inline constexpr NameTable<NodeProperty, 5> node_property_names{
    {{{NodeProperty::density, "density"},
      {NodeProperty::bulk_modulus, "bulk_modulus"},
      {NodeProperty::yield_strength, "yield_strength"},
      {NodeProperty::critical_stretch, "critical_stretch"},
      {NodeProperty::shear_modulus, "shear_modulus"}}}};
inline std::string to_string(NodeProperty p) {
  return node_property_names.name(p);
}
inline NodeProperty node_property_from_string(const std::string& s) {
  return node_property_names.parse(s, "custom_field/property");
}
// What a node property read from a file may hold [SI]: every node finite and in [node_lo,
// node_hi], the field's mean in [mean_lo, mean_hi] (a solid's value). The node bounds are wide
// on purpose: the paper's Weibull m = 0.5 bulk modulus draws nodes near 1 Pa at 0.5 mm (heavy
// lower tail), and a file may hold such a field; the upper bounds are the largest the scalar
// parameters can give (density 1e5 kg/m^3, K = rho c^2 with c <= 1e5 m/s).
struct PropertyRange {
  double node_lo, node_hi, mean_lo, mean_hi;
  const char* unit;
};
PropertyRange property_range(NodeProperty p);
// The system's per-node array of a property.
std::vector<double>& property_values(System& s, NodeProperty p);
const std::vector<double>& property_values(const System& s, NodeProperty p);

struct PropertyFieldSpec {
  NodeProperty property = NodeProperty::density;
  // One-point distribution of the property itself (SI units of the property).
  randomfields::Marginal marginal = randomfields::Marginal::gaussian(2627., 262.7);
  bool correlated = false;                    // false: independent values per node (white noise)
  randomfields::CorrelationModel correlation; // of the underlying Gaussian field
  double fluctuation_divisor = 1.;            // x <- mean + (x - mean) / divisor (RV/1000)
  // Non-empty: the values are read from this HDF5 file's dataset, shaped like the body's lattice
  // (nx, ny, nz), instead of being drawn: the same field in every realization, or, if the name
  // contains "{r}", realization r's own file ("{r}" -> r as 5 digits, e.g. r00003).
  std::string hdf5_file, hdf5_dataset;
  // The parameter section errors about this field name ("custom_field": its marginal is
  // "custom_field/marginal/sd", ...); empty: "field_<index>".
  std::string parameter_section;
  // Population mean of the property (what naive averaging, Strategy 2, puts everywhere). For an
  // HDF5 field: its spatial mean; for one file per realization ({r} in the name): the ensemble
  // mean over the files of realizations 0 .. realizations-1 (all nodes of all of them), not
  // realization 0's spatial mean.
  double mean(std::size_t realizations = 1) const;
  void validate(const std::string& prefix) const;
  bool per_realization_file() const { return hdf5_file.find("{r}") != std::string::npos; }
  std::string file_of(std::uint64_t r) const;
};

// A planar joint through the body (paper Sec. 6.1, Fig. 11): its normal lies in the x-y plane at
// angle_deg to the impact axis x; it passes through the point at `centre_fraction` of the body's
// box. thickness 0: bonds crossing the plane start broken (nodes on each side stay bonded to
// their own side, damage < 100 %); thickness > 0: every bond touching or crossing the slab
// |s| < thickness/2 starts broken, so nodes inside it start fully damaged (100 %) but keep their
// mass and still take part in contact.
struct JointSpec {
  bool enabled = false;
  // thickness 0 only: the cut faces are a closed crack (bond_cut: the cut bonds still carry
  // compression, no tension), the physically standard reading of a pre-existing crack under
  // compressive load; false: open faces, compression crosses only through contact, which
  // engages after 10 % compressive strain (0.9 of the lattice distance).
  bool closed = true;
  double thickness = 0.;  // [m]
  double angle_deg = 45.; // between the plane's normal and the impact direction
  std::array<double, 3> centre_fraction{0.5, 0.5, 0.5};
  std::array<double, 3> normal() const;
};

struct Heterogeneity {
  double node_perturbation = 0.; // amplitude / spacing of uniform node displacements (0: none)
  std::vector<PropertyFieldSpec> fields;
  JointSpec joint;
  bool random() const; // does anything change from realization to realization?
  // Strategy 2 (eqs. (31)-(32)): every random property replaced by its mean, nodes on the
  // lattice; the (deterministic) joint stays.
  // realizations: the ensemble size, for per-realization HDF5 fields (see PropertyFieldSpec::mean).
  Heterogeneity naive_average(std::size_t realizations = 1) const;
  std::string describe() const;
};

struct FieldSummary {
  NodeProperty property = NodeProperty::density;
  double mean = 0., sd = 0., min = 0., max = 0.; // over the body's nodes, this realization
};
struct AppliedHeterogeneity {
  std::vector<FieldSummary> fields;
  std::size_t joint_half_bonds_broken = 0;
};

// A body cut from a voxel label image (Shape::voxels) made of several materials: every node of
// body `body` whose voxel carries a label of `materials` takes that material's density, bulk and
// shear moduli, yield strength and critical stretch; the others keep the body's (before
// finalize(), before any random field). Throws InvalidParameter naming `where` if a material's
// compressive yield ratio differs from the body's (one ratio per body).
void apply_label_materials(System& sys, std::size_t body, const Shape& labels,
                           const std::vector<std::pair<std::int32_t, Material>>& materials,
                           const std::string& where);

// Draws realizations of a Heterogeneity on one body. Correlated fields set up their circulant
// embedding once (the costly part) and reuse it for every realization.
class HeterogeneitySampler {
public:
  HeterogeneitySampler(Heterogeneity h, const BodyLattice& body, double spacing);
  ~HeterogeneitySampler();
  const Heterogeneity& heterogeneity() const { return h_; }
  // Values of field f for realization r (length = body nodes, C order like the lattice).
  std::vector<double> field_values(std::size_t f, std::uint64_t seed, std::uint64_t r) const;
  // Applies realization r to body `body` of sys (before finalize()).
  AppliedHeterogeneity apply(System& sys, std::size_t body, std::uint64_t seed,
                             std::uint64_t r) const;

private:
  Heterogeneity h_;
  randomfields::Lattice lattice_;
  std::vector<std::unique_ptr<randomfields::GaussianFieldGenerator>> generators_;
  std::vector<std::vector<double>> file_values_;
};

} // namespace periscale::peridynamics

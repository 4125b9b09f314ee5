#pragma once
// Apparent permeability of a porous window (paper Fig. 4b): Stokes flow in the pores, Brinkman
// flow in a permeable solid, solved on deal.II with Taylor-Hood Q2/Q1 elements on the pixel mesh
// (step-22 style; a direct solver, UMFPACK, for the windows of a bounds study).
//
// Medium. Each phase has a permeability kappa [m^2]: +inf is pore fluid (Stokes), a finite
// value a permeable solid (Brinkman term mu/kappa v), 0 an impermeable solid (no-slip: every
// velocity DoF on the closure of its pixels is zero). In the window B:
//   -mu Laplace v + (mu / kappa) v + grad pi = f,   div v = 0,
// with the total pressure p = -f . x + pi, so f is the imposed mean pressure gradient -<grad p>.
//
// Bounds (our formulation, a Hill-type argument as for the paper's eq. (21); cf. the minimum
// dissipation principles for Stokes flow in Torquato, Random Heterogeneous Materials, 2002,
// ch. 14, and Du & Ostoja-Starzewski, Proc. R. Soc. A 462 (2006) 2949). The dissipation
//   D(v) = <mu grad v : grad v + (mu / kappa) |v|^2>
// is additive over sub-windows and positive. For a driving f the velocity minimizes
// D(v)/2 - <f . v> over the admissible divergence-free fields, and the minimum is
// -f . k f / (2 mu): enlarging the admissible set raises k.
//   pressure  (upper): no condition on the window boundary (the natural one, the "do-nothing"
//             outflow mu dv/dn - pi n = 0: the boundary carries the linear pressure -f . x and no
//             extra traction). Largest admissible set; the restriction of a big window's field
//             to a sub-window is admissible there, so <k^p_delta> falls with delta toward
//             k_eff from above.
//   velocity  (lower): v = U on the whole window boundary, so <v> = U exactly; R U . U = D(v)
//             defines the apparent resistivity R and k^v = mu R^-1. Uniform boundary values
//             glue across sub-windows, so <R_delta> falls with delta and <R_delta>^-1 rises
//             toward k_eff from below. Needs kappa > 0 in every phase: with no-slip solid the
//             velocity would jump from U to 0 where the boundary meets the solid (unbounded
//             dissipation). The bound therefore belongs to the Brinkman medium and tends to 0 as
//             kappa_solid -> 0, while the pressure bound tends to the no-slip Stokes value.
//   periodic  (in between, not a bound): v, pi periodic; for a periodic medium (e.g. the square
//             array of cylinders of Sangani & Acrivos 1982) this is the exact permeability.
// Per window k^v <= k^per <= k^p (Loewner), because the discrete admissible sets are nested;
// the tests check that ordering and the sub-window inequalities on random windows.
// The gradient form of the viscous term (not 2 mu D : D) makes the natural condition the
// do-nothing one, under which a Poiseuille profile is exact; for divergence-free fields the two
// forms differ by a boundary term only, which vanishes per volume in the ergodic limit, so the
// effective permeability is the same.
// Enclosed pores (no-slip walls all round) carry no flow; their pressure level is pinned.
#include "periscale/homogenization/microstructure.h"

#include "periscale/core/names.h"

#include <string>
#include <vector>

namespace periscale::homogenization {

enum class FlowBoundaryCondition { pressure, velocity, periodic };
inline constexpr NameTable<FlowBoundaryCondition, 3> flow_boundary_condition_names{
    {{{FlowBoundaryCondition::pressure, "pressure"},
      {FlowBoundaryCondition::velocity, "velocity"},
      {FlowBoundaryCondition::periodic, "periodic"}}}};
inline std::string to_string(FlowBoundaryCondition b) {
  return flow_boundary_condition_names.name(b);
}
inline FlowBoundaryCondition flow_boundary_condition_from_string(const std::string& s) {
  return flow_boundary_condition_names.parse(s, "boundary_conditions");
}

struct FlowOptions {
  // per phase id: permeability [m^2]; +inf = pore fluid, 0 = impermeable (no-slip) solid
  std::vector<double> phase_permeability;
  int elements_per_pixel = 1; // Q2/Q1 cells per pixel edge
};

struct ApparentPermeability {
  FlowBoundaryCondition bc = FlowBoundaryCondition::pressure;
  int dim = 2;
  std::vector<double> k;           // dim x dim row-major [m^2], symmetric part (+inf: unbounded)
  double asymmetry = 0.;           // max |M_ij - M_ji| / max |M_ii| of the response matrix M
  double balance = 0.;             // pressure/periodic: max |<f.v> - D(v)| / max D over the loads;
                                   // velocity: max |<v> - U|
  std::vector<double> dissipation; // D(v) per unit load case, pixel units (mu = 1)
  double seconds = 0.;
};

struct PermeabilityResult {
  std::vector<ApparentPermeability> tensors; // one per requested BC, in order
  double porosity = 0.;                      // fraction of pore-fluid pixels
  bool unbounded = false; // no resisting phase in the window: every k is +inf, nothing solved
  std::size_t dofs = 0, cells = 0;
  double seconds = 0.;
  const ApparentPermeability& get(FlowBoundaryCondition bc) const;
};

// Throws InvalidParameter for a missing or negative phase permeability, or for the velocity
// condition with an impermeable phase (parameter "permeability/solid_permeability").
PermeabilityResult solve_permeability_window(const Microstructure& m, const FlowOptions& o,
                                             const std::vector<FlowBoundaryCondition>& bcs);

} // namespace periscale::homogenization

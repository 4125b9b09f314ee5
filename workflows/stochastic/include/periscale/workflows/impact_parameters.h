#pragma once
// Parameter sections of the steel-on-granite impact problem (paper Fig. 8), shared by the
// `impact` workflow and the stochastic studies: geometry, materials (Table 1), discretization,
// bond rules, solver, contact, tracers. Declare/parse pairs; parse validates everything.
#include "periscale/peridynamics/impact_run.h"

#include <deal.II/base/parameter_handler.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace periscale::workflows {

struct ImpactDefaults {
  double spacing = 0.5e-3;                                            // [m]
  double safety_factor = peridynamics::SolverOptions{}.safety_factor; // [-]
  double end_time = 250e-6;                                           // [s]
  double speed = 100.;                                                // [m/s]
};

struct ImpactSetup {
  peridynamics::ImpactProblem problem; // bodies, options, tracer fit; speed/end time if declared
  int threads = 0;                     // OpenMP threads (0: OMP_NUM_THREADS)
  std::vector<std::array<double, 3>> extra_points;
};

// speed_and_end_time = false: the caller sets them per case (studies list several).
void declare_impact_problem(dealii::ParameterHandler& prm, const ImpactDefaults& d = {},
                            bool speed_and_end_time = true);
// paper_bodies = false: the solver, contact and discretization only (the bodies are the
// problem section's), without the checks of the spacing against geometry/.
ImpactSetup parse_impact_problem(dealii::ParameterHandler& prm, bool speed_and_end_time = true,
                                 bool paper_bodies = true);

// The impactor moves along +x at `speed` [m/s].
void set_impact_speed(peridynamics::ImpactProblem& p, double speed);

std::array<double, 3> parse3(const std::string& s, const std::string& name);
std::uint64_t fnv(const std::string& text); // FNV-1a
// Resolved parameters without the named subsections (for result signatures).
std::string strip_subsections(std::string prm_text, const std::vector<std::string>& sections);
std::string fmt(double v, int precision = 5);

} // namespace periscale::workflows

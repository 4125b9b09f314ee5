#pragma once
// The `problem` section: a user-defined problem in the parameter file (bodies of any shape with
// their materials and initial velocities, named shapes, boundary conditions, pre-cracks and
// probes; docs/problem-files.md). The lists in `problem` name the sections that follow
// (`body: NAME`, `shape: NAME`, `boundary: NAME`, `crack: NAME`, `probe: NAME`): they are read
// in a first pass (App::parse with declare_named), the named sections declared, and the file
// read again. With every list empty the workflow poses the paper's problem (geometry/ etc.).
#include "periscale/peridynamics/heterogeneity.h"
#include "periscale/peridynamics/specimen_run.h"

#include <deal.II/base/parameter_handler.h>

#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace periscale::workflows {

// problem/ (the lists and the history sampling)
void declare_problem_lists(dealii::ParameterHandler& prm);
// One section per name listed in `listed` (a handler holding the first pass's values).
void declare_problem_sections(dealii::ParameterHandler& prm,
                              const dealii::ParameterHandler& listed);
// --help text of the named sections (their keys, defaults and documentation)
std::string problem_sections_help();

// Whether the file defines its own problem (problem/bodies is not empty).
bool has_user_problem(dealii::ParameterHandler& prm);

// Everything of the problem sections, validated: names resolved (a body, shape or boundary that
// does not exist is an error naming the entry), shapes checked, bodies that overlap refused.
// Relative table files are read from base_dir (the parameter file's folder). Solver options,
// end time and output times are the caller's.
// A crack-tip probe (problem outputs): the path from `from` to `to` and the band about it [m].
struct CrackTipProbe {
  std::string name;
  std::array<double, 3> from{}, to{};
  double width = 0.003;
  // the tip: the largest distance along the path [m] of the points (x, y, z flattened) within
  // width / 2 of it and between its ends (NaN: none); `count` gets how many there are
  double tip(const std::vector<double>& points, std::size_t* count = nullptr) const;
};

struct UserProblem {
  std::vector<peridynamics::BodySpec> bodies;
  std::vector<peridynamics::PrescribedMotion> boundaries;
  std::vector<peridynamics::AppliedLoad> loads; // boundary: sections of kind traction, body_force
  std::vector<peridynamics::PreCrack> cracks;
  std::vector<peridynamics::PointProbe> points; // point probes and the points of lines
  std::vector<std::string> point_probe_of;      // per point: the probe it belongs to
  std::vector<peridynamics::PlaneProbe> planes;
  std::vector<CrackTipProbe> crack_tips;
  std::size_t history_samples = 500;
  std::vector<peridynamics::Heterogeneity> heterogeneity; // per body (random fields, nodes)
  // per body: materials by voxel label (shape = voxels, label_materials; empty: one material)
  std::vector<std::vector<std::pair<std::int32_t, peridynamics::Material>>> label_materials;
  std::uint64_t seed = 20161;
};
UserProblem parse_user_problem(dealii::ParameterHandler& prm,
                               const std::filesystem::path& base_dir);

// The section entry of a library error about a body or boundary condition ("disc/shape" ->
// "body: disc/shape", "push/region" -> "boundary: push/region"); others unchanged.
std::string problem_entry(const UserProblem& up, const std::string& parameter);

// Table 1 materials by name ("westerly_granite", "steel_4340"): the values the impact
// workflow's column/ and impactor/ sections default to, bit for bit.
peridynamics::Material table1_material(const std::string& preset, const std::string& where);

} // namespace periscale::workflows

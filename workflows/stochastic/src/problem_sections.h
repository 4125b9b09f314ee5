#pragma once
// What the problem section's files share (problem_declarations.cc declares the sections,
// problem_parameters.cc reads them, problem_voxels.cc reads the voxel keys): the kinds of named
// section and their names.
#include "periscale/peridynamics/material.h"
#include "periscale/peridynamics/shape.h"

#include <deal.II/base/parameter_handler.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace periscale::workflows::problem_detail {

// the kinds of named section, in the order of problem/'s lists
struct NamedKind {
  const char* list;   // entry of problem/
  const char* prefix; // section "prefix: NAME"
};
inline constexpr NamedKind kinds[] = {{"bodies", "body"},
                                      {"shapes", "shape"},
                                      {"boundary_conditions", "boundary"},
                                      {"cracks", "crack"},
                                      {"probes", "probe"}};

std::string section(const char* prefix, const std::string& name); // "prefix: name"
// The names of one list, checked: distinct, letters, digits and underscores (they become
// section names and CSV column names).
std::vector<std::string> names_of(const std::string& value, const std::string& entry);

// shape = voxels in the current section `where`: the label image of labels_hdf5_file (relative
// to base), placed at corner, the labels inside
peridynamics::Shape voxel_shape(dealii::ParameterHandler& prm, const std::filesystem::path& base,
                                const std::string& where);
// the current body section's label_materials (LABEL: PRESET pairs), each with the body's
// compressive yield ratio; an error unless the body's shape is voxels
std::vector<std::pair<std::int32_t, peridynamics::Material>>
label_materials(dealii::ParameterHandler& prm, const std::string& where, bool voxels,
                double compressive_yield_ratio);

} // namespace periscale::workflows::problem_detail

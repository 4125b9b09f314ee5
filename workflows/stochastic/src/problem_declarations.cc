// The problem section's declarations (problem_parameters.h): problem/'s lists, one section per
// listed name, and their --help text.
#include "periscale/peridynamics/heterogeneity.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/problem_parameters.h"
#include "periscale/workflows/random_field_parameters.h"
#include "problem_sections.h"

#include "periscale/core/errors.h"

#include <functional>
#include <map>
#include <regex>
#include <sstream>

namespace periscale::workflows {

using namespace periscale::peridynamics;
namespace P = dealii::Patterns;
using dealii::ParameterHandler;

namespace problem_detail {

std::string section(const char* prefix, const std::string& name) {
  return std::string(prefix).append(": ").append(name);
}

// The names of one list, checked: distinct, letters, digits and underscores (they become
// section names and CSV column names).
std::vector<std::string> names_of(const std::string& value, const std::string& entry) {
  const auto names = split_list(value);
  static const std::regex ok("[A-Za-z][A-Za-z0-9_]*");
  for (const auto& n : names)
    if (!std::regex_match(n, ok))
      throw InvalidParameter(entry, n,
                             "names of letters, digits and underscores, starting with a letter");
  require_distinct(entry, names);
  return names;
}

} // namespace problem_detail

using problem_detail::kinds;
using problem_detail::names_of;
using problem_detail::section;

namespace {

void declare_geometry(ParameterHandler& prm, const std::string& default_shape) {
  prm.declare_entry("shape", default_shape,
                    P::Selection("box|cylinder|sphere|union|difference|voxels"),
                    "box (corner, size), cylinder (centre, axis, radius, length), sphere (centre, "
                    "radius), union or difference of the shape: sections named in parts (a "
                    "difference keeps what lies in the first part and in none of the others: "
                    "holes, notches), voxels (a label image: labels_hdf5_file, voxel_size, "
                    "corner, labels).");
  prm.declare_entry("corner", "0, 0, 0", P::Anything(),
                    "box: min corner x, y, z [m]; voxels: the image's min corner (its offset).");
  prm.declare_entry("labels_hdf5_file", "", P::Anything(),
                    "voxels: an HDF5 file holding a 3-D integer label image (axes x, y, z; C "
                    "order, z fastest), e.g. a segmented CT scan or a microstructure's phase "
                    "ids; relative to the parameter file's folder.");
  prm.declare_entry("labels_dataset", "/labels", P::Anything(),
                    "voxels: the dataset of labels_hdf5_file.");
  prm.declare_entry("voxel_size", "0.001", P::Double(0., 10.), "voxels: voxel edge [m].");
  prm.declare_entry("labels", "", P::Anything(),
                    "voxels: the labels inside the shape (comma-separated integers; empty: "
                    "every label > 0).");
  prm.declare_entry("size", "0.01, 0.01, 0.01", P::Anything(), "box: edge lengths x, y, z [m].");
  prm.declare_entry("centre", "0, 0, 0", P::Anything(),
                    "cylinder (middle of its axis), sphere: x, y, z [m].");
  prm.declare_entry("axis", "0, 0, 1", P::Anything(), "cylinder: axis direction x, y, z.");
  prm.declare_entry("radius", "0.005", P::Double(0., 10.), "cylinder, sphere: radius [m].");
  prm.declare_entry("length", "0.01", P::Double(0., 10.), "cylinder: length along the axis [m].");
  prm.declare_entry("parts", "", P::Anything(),
                    "union, difference: names of shape: sections (problem/shapes).");
}

void declare_body(ParameterHandler& prm) {
  prm.declare_entry("material", "westerly_granite",
                    P::Selection("westerly_granite|steel_4340|custom"),
                    "A Table 1 material (westerly_granite, steel_4340: the impact workflow's "
                    "column/ and impactor/ defaults), or custom (density, bulk_sound_speed, "
                    "yield_strength, critical_stretch and shear_modulus below are then required). "
                    "An entry below set for a preset replaces the preset's value.");
  prm.declare_entry("density", "", P::Anything(), "Mass density [kg/m^3], in (0, 1e5].");
  prm.declare_entry("bulk_sound_speed", "", P::Anything(),
                    "Bulk sound speed sqrt(K/rho) [m/s], in (0, 1e5].");
  prm.declare_entry("yield_strength", "", P::Anything(), "Yield strength Y [Pa], > 0.");
  prm.declare_entry("critical_stretch", "", P::Anything(), "Critical bond stretch s0 [-], > 0.");
  prm.declare_entry("shear_modulus", "", P::Anything(),
                    "Shear modulus G [Pa], > 0 (solver/bond_model = lps only).");
  prm.declare_entry("compressive_yield_ratio", "", P::Anything(),
                    "Y_c / Y [-], in (0, 1e6] (preset and custom default 1).");
  prm.declare_entry("velocity", "0, 0, 0", P::Anything(), "Initial velocity x, y, z [m/s].");
  declare_geometry(prm, "box");
  prm.declare_entry("label_materials", "", P::Anything(),
                    "shape = voxels: materials by label, as LABEL: PRESET pairs "
                    "(\"1: westerly_granite, 2: steel_4340\"); nodes of other labels take the "
                    "body's material. Each node takes its voxel's density, K, G, Y and s0.");
  // heterogeneity (realization 0 of problem/seed; an ensemble draws realization r of it)
  prm.declare_entry("node_perturbation", "0", P::Double(0., 0.5),
                    "Amplitude of uniform random node displacements, in spacings (0: none).");
  prm.declare_entry("random_property", "none",
                    P::Selection("none|" + node_property_names.allowed()),
                    "A random field of this node property over the body (SI units: kg/m^3, Pa, "
                    "Pa, -, Pa), drawn from the subsections correlation and marginal (or read "
                    "from random_hdf5_file); none: the material's value everywhere.");
  prm.declare_entry("random_hdf5_file", "", P::Anything(),
                    "If set: the field from this HDF5 file (one double per node of the body's "
                    "lattice box, nx x ny x nz in C order, z fastest) instead of a draw.");
  prm.declare_entry("random_hdf5_dataset", "/field", P::Anything(), "Dataset in random_hdf5_file.");
  CorrelationParameters::declare(prm, "1", 3e-3);
  MarginalParameters::declare(prm);
}

void declare_boundary(ParameterHandler& prm) {
  prm.declare_entry("region", "", P::Anything(),
                    "The nodes it holds: 'body NAME' (every node of a body), 'face F of NAME' "
                    "(F one of -x, +x, -y, +y, -z, +z: the layer of nodes within one spacing of "
                    "that face of the body's box), or 'shape NAME' (the nodes inside a shape: "
                    "section, of the body given in `body`, or of every body).");
  prm.declare_entry("body", "", P::Anything(),
                    "With region 'shape NAME': only this body's nodes (empty: every body's).");
  prm.declare_entry("kind", "velocity",
                    P::Selection("velocity|displacement|fixed|traction|body_force"),
                    "velocity [m/s] or displacement from the reference position [m] per "
                    "component, times the time function; fixed: zero velocity on every "
                    "component (a support); traction [Pa] on a face (each node of the region "
                    "carries traction x h^2: use a 'face F of NAME' region) or body_force "
                    "[N/m^3] (each node carries it x h^3), times the time function ('-': 0).");
  prm.declare_entry("prescribed", "-, -, -", P::Anything(),
                    "x, y, z: a number, or '-' for a free component (e.g. '-, -0.1, -': a "
                    "push along -y, free laterally).");
  prm.declare_entry("time_function", "constant", P::Anything(),
                    "constant | ramp T0 T1 (0 before T0 [s], linear to 1 at T1, 1 after) | table "
                    "FILE.csv (two columns t [s], f; piecewise linear, held at the ends; a "
                    "relative path is read from the parameter file's folder).");
}

void declare_crack(ParameterHandler& prm) {
  prm.declare_entry("point", "0, 0, 0", P::Anything(), "A point of the crack plane x, y, z [m].");
  prm.declare_entry("normal", "1, 0, 0", P::Anything(), "The plane's normal x, y, z.");
  prm.declare_entry("thickness", "0", P::Double(0., 1.),
                    "[m]: the bonds touching the slab |s| < thickness / 2 break too (0: the bonds "
                    "crossing the plane).");
  prm.declare_entry("extent", "", P::Anything(),
                    "A shape: section: only bonds meeting the plane inside it break (a thin box: "
                    "a rectangular crack, a notch); empty: the whole plane.");
  prm.declare_entry("body", "", P::Anything(), "Only this body's bonds (empty: every body's).");
  prm.declare_entry("closed", "false", P::Bool(),
                    "A closed crack carries compression (bond_cut); open: contact only.");
}

void declare_probe(ParameterHandler& prm) {
  prm.declare_entry("kind", "point", P::Selection("point|line|plane|crack_tip"),
                    "point: displacement and velocity of the node nearest `point`; line: `count` "
                    "points from `point` to `to`; plane: mass-weighted mean velocity of the nodes "
                    "within h/2 of the plane through `point` with `normal`; crack_tip: at each "
                    "output time the farthest bond broken since t = 0 along the path from "
                    "`point` to `to` within `width`, and the tip's speed between output times.");
  prm.declare_entry("width", "0.003", P::Double(0., 10.),
                    "crack_tip: width [m] of the band about the path in which broken bonds "
                    "count.");
  prm.declare_entry("point", "0, 0, 0", P::Anything(), "x, y, z [m] (reference configuration).");
  prm.declare_entry("to", "0, 0, 0", P::Anything(), "line: end point x, y, z [m].");
  prm.declare_entry("count", "10", P::Integer(2, 10000), "line: number of points.");
  prm.declare_entry("normal", "1, 0, 0", P::Anything(), "plane: normal x, y, z.");
  prm.declare_entry("body", "", P::Anything(), "plane: only this body's nodes (empty: all).");
}

const std::map<std::string, std::function<void(ParameterHandler&)>>& declarers() {
  static const std::map<std::string, std::function<void(ParameterHandler&)>> d{
      {"body", declare_body},
      {"shape", [](ParameterHandler& p) { declare_geometry(p, "box"); }},
      {"boundary", declare_boundary},
      {"crack", declare_crack},
      {"probe", declare_probe}};
  return d;
}

} // namespace

void declare_problem_lists(ParameterHandler& prm) {
  prm.enter_subsection("problem");
  prm.declare_entry("bodies", "", P::Anything(),
                    "Names of the bodies of a problem of your own, each defined in a section "
                    "'body: NAME' (material, shape, velocity). Empty: the paper's steel block on "
                    "a granite column (geometry/, impactor/, column/, impact/). See "
                    "docs/problem-files.md and examples/problems/.");
  prm.declare_entry("shapes", "", P::Anything(),
                    "Names of 'shape: NAME' sections: parts of union and difference bodies, "
                    "boundary regions, crack extents.");
  prm.declare_entry("boundary_conditions", "", P::Anything(),
                    "Names of 'boundary: NAME' sections: prescribed velocity or displacement "
                    "per component with a time function, or a fixed support, on a region; the "
                    "reaction force of each is recorded (load_time.csv).");
  prm.declare_entry("cracks", "", P::Anything(),
                    "Names of 'crack: NAME' sections: pre-cracks (planes, rectangles).");
  prm.declare_entry("probes", "", P::Anything(),
                    "Names of 'probe: NAME' sections: points, lines and planes recorded on "
                    "history_samples equal intervals (probes.csv, planes.csv).");
  prm.declare_entry("seed", "20161", P::Integer(0),
                    "Seed of the bodies' random fields and node perturbations: a single run "
                    "is realization 0, an ensemble's realization r is drawn from (seed, r) "
                    "only; the same seed gives the same numbers on any thread or rank count.");
  prm.declare_entry("history_samples", "500", P::Integer(1, 1000000),
                    "Reactions, probes and damage are recorded on this many equal intervals "
                    "of the run.");
  prm.leave_subsection();
}

void declare_problem_sections(ParameterHandler& prm, const ParameterHandler& listed) {
  auto& l = const_cast<ParameterHandler&>(listed); // (get needs enter_subsection)
  l.enter_subsection("problem");
  std::vector<std::pair<std::string, std::vector<std::string>>> found;
  for (const auto& k : kinds) {
    std::vector<std::string> names;
    try {
      names = names_of(l.get(k.list), std::string("problem/") + k.list);
    } catch (const std::exception&) {
      // reported by the second pass, which parses the same value
    }
    found.emplace_back(k.prefix, names);
  }
  l.leave_subsection();
  for (const auto& [prefix, names] : found)
    for (const auto& n : names) {
      prm.enter_subsection(section(prefix.c_str(), n));
      declarers().at(prefix)(prm);
      prm.leave_subsection();
    }
}

std::string problem_sections_help() {
  std::ostringstream o;
  o << "\nNamed sections of a problem of your own (one per name in the problem/ lists; "
       "docs/problem-files.md):\n";
  for (const auto& k : kinds) {
    ParameterHandler t;
    t.enter_subsection(section(k.prefix, "NAME"));
    declarers().at(k.prefix)(t);
    t.leave_subsection();
    std::ostringstream s;
    t.print_parameters(s, ParameterHandler::PRM);
    std::istringstream in(s.str());
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) o << "  # " << line << "\n"; // (not a --help entry of the workflow)
  }
  return o.str();
}

bool has_user_problem(ParameterHandler& prm) {
  prm.enter_subsection("problem");
  const bool any = !split_list(prm.get("bodies")).empty();
  prm.leave_subsection();
  return any;
}

} // namespace periscale::workflows

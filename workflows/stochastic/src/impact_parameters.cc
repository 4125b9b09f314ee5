#include "periscale/workflows/impact_parameters.h"

#include "periscale/core/hash.h"

#include "periscale/core/errors.h"
#include "periscale/workflows/app.h"

#include <deal.II/base/utilities.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <thread>

namespace periscale::workflows {

using namespace periscale::peridynamics;
namespace P = dealii::Patterns;
using dealii::ParameterHandler;

namespace {
std::string num(double v) {
  std::ostringstream o;
  o << std::setprecision(12) << v;
  return o.str();
}
} // namespace

void set_impact_speed(ImpactProblem& p, double speed) {
  p.speed = speed;
  p.bodies.at(0).velocity = {speed, 0., 0.};
}

std::string strip_subsections(std::string t, const std::vector<std::string>& sections) {
  for (const auto& sec : sections) {
    const auto a = t.find("subsection " + sec + "\n");
    if (a != std::string::npos) t.erase(a, t.find("\nend", a) + 4 - a);
  }
  return t;
}

std::array<double, 3> parse3(const std::string& s, const std::string& name) {
  std::vector<double> v;
  try {
    v = parse_double_list(s);
  } catch (const std::exception&) {
    throw InvalidParameter(name, s, "three lengths [m]: x, y, z (numbers)");
  }
  for (double x : v)
    if (!std::isfinite(x)) throw InvalidParameter(name, s, "three finite lengths [m]: x, y, z");
  if (v.size() != 3) throw InvalidParameter(name, s, "three lengths [m]: x, y, z");
  return {v[0], v[1], v[2]};
}

static void declare_material(ParameterHandler& prm, const std::string& name, const Material& m,
                             double sound_speed) {
  prm.enter_subsection(name);
  prm.declare_entry("density", std::to_string(m.density), P::Double(0., 1e5),
                    "Mass density [kg/m^3] (Table 1), in (0, 1e5].");
  prm.declare_entry("bulk_sound_speed", std::to_string(sound_speed), P::Double(0., 1e5),
                    "Bulk sound speed sqrt(K/rho) [m/s] (Table 1), in (0, 1e5]; K = rho c^2.");
  prm.declare_entry("yield_strength", std::to_string(m.yield_strength), P::Double(0.),
                    "Yield strength Y [Pa] (Table 1), > 0; bond yield stretch 2Y/(3K).");
  prm.declare_entry("critical_stretch", std::to_string(m.critical_stretch), P::Double(0.),
                    "Critical bond stretch s0 [-] (Table 1), > 0.");
  prm.declare_entry(
      "compressive_yield_ratio", num(m.compressive_yield_ratio), P::Double(0., 1e6),
      "Compressive over tensile yield strength Y_c / Y [-], in (0, 1e6]: bonds "
      "yield at stretch 2Y/(3K) in tension and at -Y_c/Y times that in "
      "compression (microelastic, microplastic). 1 is the paper's symmetric law "
      "(Fig. 6). Rock is far stronger in compression (granites: unconfined compressive "
      "strength 100-250 MPa, 10-20 times the tensile; Table 1: Y = 9.8 MPa): at 1 the "
      "100 m/s pulse (~1.2 GPa) flows plastically from the impact face "
      "(docs/peridynamics.md, \"Compressive yield\"). A random yield field scales both.");
  prm.declare_entry("shear_modulus", num(m.shear_modulus), P::Double(0.),
                    "Shear modulus G [Pa], > 0, used only by solver/bond_model = lps (bond-based "
                    "peridynamics has nu = 1/4 and takes K alone). Granite: from the measured "
                    "longitudinal speed 5.33 km/s, G = 3/4 (rho c_L^2 - K); steel: handbook AISI "
                    "4340 (E 205 GPa, nu 0.29). A random bulk modulus field scales G with it.");
  prm.leave_subsection();
}

static Material parse_material(ParameterHandler& prm, const std::string& name) {
  prm.enter_subsection(name);
  const double rho = prm.get_double("density"), c = prm.get_double("bulk_sound_speed");
  const double Y = prm.get_double("yield_strength"), s0 = prm.get_double("critical_stretch");
  const double G = prm.get_double("shear_modulus");
  const double compressive_yield_ratio = prm.get_double("compressive_yield_ratio");
  prm.leave_subsection();
  // checked before K = rho c^2 is formed, so that an error names what the user set; the upper
  // bounds (above osmium's density, above diamond's sound speed) keep K and the stable time
  // step finite
  require_in_range(name + "/density", rho, 0., 1e5, true, false);
  require_in_range(name + "/bulk_sound_speed", c, 0., 1e5, true, false);
  Material m = Material::from_sound_speed(name, rho, c, Y, s0);
  m.shear_modulus = G;
  m.compressive_yield_ratio = compressive_yield_ratio;
  m.validate(name);
  return m;
}

void declare_impact_problem(ParameterHandler& prm, const ImpactDefaults& d,
                            bool speed_and_end_time) {
  prm.enter_subsection("geometry");
  prm.declare_entry("impactor_size", "0.005, 0.02, 0.02", P::List(P::Double(0.), 3, 3),
                    "Steel impactor edge lengths x, y, z [m] (Fig. 8: 0.5 x 2 x 2 cm).");
  prm.declare_entry("column_size", "0.04, 0.02, 0.02", P::List(P::Double(0.), 3, 3),
                    "Granite column edge lengths x, y, z [m] (Fig. 8: 4 x 2 x 2 cm). The "
                    "impactor's cells end where the column's begin, so facing nodes are one "
                    "spacing apart, and it is centred on the column's cross-section.");
  prm.leave_subsection();
  declare_material(prm, "impactor", Material::steel_4340(), 3212.);
  declare_material(prm, "column", Material::westerly_granite(), 3750.);
  if (speed_and_end_time) {
    prm.enter_subsection("impact");
    prm.declare_entry("speed", num(d.speed), P::Double(0.),
                      "Impactor speed along +x [m/s] (paper: 100 and 4000).");
    prm.leave_subsection();
  }
  prm.enter_subsection("discretization");
  prm.declare_entry("spacing", num(d.spacing), P::Double(0.),
                    "Lattice spacing h [m] (paper 0.5 mm).");
  prm.declare_entry("horizon_factor", "3", P::Double(1., 20.), "Horizon delta = factor * h.");
  prm.declare_entry("partial_volume", "linear", P::Selection(partial_volume_names.allowed()),
                    "Partial-volume factor of bonds near the horizon: none, or linear "
                    "(Parks et al. 2008, LAMMPS PERI: beta = (delta + h/2 - r)/h beyond "
                    "delta - h/2).");
  prm.declare_entry("surface_correction", "none", P::Selection(surface_correction_names.allowed()),
                    "Surface correction near free faces: none, or energy (bond factor "
                    "(g_i + g_j)/2, g = bulk/actual dilatation energy).");
  prm.leave_subsection();
  prm.enter_subsection("bond_rules");
  prm.declare_entry("stiffness", "harmonic", P::Selection(stiffness_rule_names.allowed()),
                    "Micromodulus of a bond between nodes of different K (series = harmonic).");
  prm.declare_entry("critical_stretch", "minimum", P::Selection(strength_rule_names.allowed()),
                    "s0 of a bond between nodes of different s0 (minimum = weakest link).");
  prm.declare_entry("yield", "minimum", P::Selection(strength_rule_names.allowed()),
                    "Yield strength of a bond between nodes of different Y.");
  prm.leave_subsection();
  prm.enter_subsection("solver");
  prm.declare_entry("bond_model", "microplastic", P::Selection(bond_model_names.allowed()),
                    "Bond force law (Fig. 6): elastic_brittle (no yield), microelastic "
                    "(plateau, reversible), microplastic (plateau, keeps plastic stretch); or "
                    "lps: state-based linear peridynamic solid (Silling et al. 2007) with K and "
                    "the materials' shear_modulus G, elastic to failure at the critical stretch "
                    "(no yield; docs/peridynamics.md).");
  prm.declare_entry("influence_function", "one", P::Selection(influence_function_names.allowed()),
                    "lps only: influence function omega(|xi|), one (Peridigm, LAMMPS peri/lps) "
                    "or inverse_distance (delta / |xi|).");
  prm.declare_entry("micromodulus_exponent", "0", P::Double(-3., 3.),
                    "Bond-based models only: micromodulus profile c(|xi|) = c a (delta / "
                    "|xi|)^alpha, alpha this exponent [-], a such that the lattice's bulk "
                    "modulus stays that of the constant micromodulus (it moves stiffness between "
                    "near and far bonds: wave dispersion). 0: the paper's constant micromodulus. "
                    "The effective nonlocal model (effective_model/) fits it.");
  prm.declare_entry("safety_factor", num(d.safety_factor), P::Double(0., 1.),
                    "dt = S * min_i dt_i, Silling-Askari stable step (paper used 0.1).");
  if (speed_and_end_time)
    prm.declare_entry("end_time", num(d.end_time), P::Double(0.), "Simulated time [s].");
  prm.declare_entry("max_speed", "1e5", P::Double(0.),
                    "A node faster than this [m/s] stops "
                    "the run as unstable.");
  // More threads than the machine's logical CPUs only oversubscribe the cores (and 10^5 of
  // them exhaust the stacks): the bound is this machine's count, said in --help.
  const int cpus = int(std::max(1u, std::thread::hardware_concurrency()));
  prm.declare_entry("threads", "0", P::Integer(0, cpus),
                    "OpenMP threads per process (0: OMP_NUM_THREADS, else the cores shared among "
                    "the ranks of a node); at most the logical CPUs of this machine (" +
                        std::to_string(cpus) + " here).");
  prm.declare_entry("max_energy_growth", "0.02", P::Double(0.),
                    "Stop the run as unstable when the total energy exceeds the initial energy by "
                    "this fraction (it can only fall: bonds break and yield).");
  prm.leave_subsection();
  prm.enter_subsection("contact");
  const peridynamics::ContactParameters contact; // the defaults are the library's
  prm.declare_entry("enabled", contact.enabled ? "true" : "false", P::Bool(),
                    "Short-range repulsive forces.");
  prm.declare_entry("distance_factor", num(contact.distance_factor), P::Double(0., 1.),
                    "d_ij = min(factor |X_i - X_j|, max_distance_factor h) (Silling & Askari "
                    "2005; LAMMPS peri/pmb).");
  prm.declare_entry("max_distance_factor", num(contact.max_distance_factor), P::Double(0., 3.),
                    "See distance_factor.");
  prm.declare_entry("contact_factor", num(contact.contact_factor), P::Double(0.),
                    "Contact stiffness in units of the "
                    "micromodulus c.");
  prm.declare_entry("skin_factor", num(contact.skin_factor), P::Double(0., 2.),
                    "Verlet skin [h]; the contact list is rebuilt after skin/2 of motion.");
  prm.declare_entry("max_travel_fraction", num(contact.max_travel_fraction), P::Double(0., 1.),
                    "Time-step bound of the contact: at the largest initial speed a node moves at "
                    "most this fraction of the smallest contact distance (0.9 h) per step "
                    "(dt <= f 0.9 h / v; not scaled by the safety factor; active at high impact "
                    "speed: 1 mm, 4000 m/s).");
  prm.leave_subsection();
  prm.enter_subsection("spall");
  prm.declare_entry("rear_fraction", "0.25", P::Double(0., 0.5),
                    "Rear-end ejection criterion: the rear part of the column [fraction of its "
                    "length] searched for fast material.");
  prm.declare_entry(
      "speed_excess", "50", P::Double(0.),
      "Rear-end ejection: a rear node is ejecting when its speed exceeds the "
      "column's median speed by this much [m/s] (paper Sec. 6.2: spall above 99 m/s, "
      "bulk 20-30 m/s at 100 m/s impact); ejecting when >= 0.1 % of the column mass.");
  prm.declare_entry("damage_threshold", "0.4", P::Double(0., 1.),
                    "Damage-plane criterion: the rear-most lattice slab in the rear half with at "
                    "least this mean damage and the material behind it moving away.");
  prm.leave_subsection();
  prm.enter_subsection("tracers");
  prm.declare_entry("threshold_fraction", "1e-3", P::Double(0., 1.),
                    "A tracer 'first moves' when its speed exceeds this fraction of the "
                    "impact speed.");
  prm.declare_entry(
      "section_threshold_fraction", "0.1", P::Double(0., 1.),
      "Bulk front: a cross-section of the column is reached when its mass-weighted mean "
      "x-velocity exceeds this fraction of the impact speed; the bulk-front speed is the line "
      "through those times over fit_from..fit_to, reported beside the first-motion speed. At "
      "4000 m/s the first motion of single centre-line nodes varies chaotically between "
      "realizations, a section's momentum does not (docs/peridynamics.md, 'Wave speed at "
      "4000 m/s'); the shock decays, and 0.1 is the fraction it still passes over the whole "
      "fit range at 1 mm.");
  prm.declare_entry("fit_from", "0.2", P::Double(0., 1.),
                    "Wave-speed fit uses tracers from this fraction of the column length "
                    "(after the initial rise, Fig. 8) ...");
  prm.declare_entry("fit_to", "0.9", P::Double(0., 1.), "... to this fraction.");
  prm.declare_entry(
      "extra_points", "", P::Anything(),
      "More tracers anywhere: points 'x,y,z; x,y,z; ...' or 'x,y,z|x,y,z' [m] (reference "
      "configuration, nearest node); recorded in extra_tracers.csv, not used in the "
      "wave-speed fit.");
  prm.leave_subsection();
}

ImpactSetup parse_impact_problem(ParameterHandler& prm, bool speed_and_end_time,
                                 bool paper_bodies) {
  ImpactSetup s;
  auto& pb = s.problem;
  double speed = 100.;
  prm.enter_subsection("geometry");
  const auto isz = parse3(prm.get("impactor_size"), "geometry/impactor_size");
  const auto csz = parse3(prm.get("column_size"), "geometry/column_size");
  prm.leave_subsection();
  const Material steel = parse_material(prm, "impactor");
  const Material granite = parse_material(prm, "column");
  if (speed_and_end_time) {
    prm.enter_subsection("impact");
    speed = prm.get_double("speed");
    prm.leave_subsection();
  }
  auto& o = pb.options;
  prm.enter_subsection("discretization");
  o.spacing = prm.get_double("spacing");
  o.horizon_factor = prm.get_double("horizon_factor");
  o.partial_volume = partial_volume_from_string(prm.get("partial_volume"));
  o.surface_correction = surface_correction_from_string(prm.get("surface_correction"));
  prm.leave_subsection();
  prm.enter_subsection("bond_rules");
  o.stiffness_rule = stiffness_rule_from_string(prm.get("stiffness"));
  o.critical_stretch_rule =
      strength_rule_from_string(prm.get("critical_stretch"), "bond_rules/critical_stretch");
  o.yield_rule = strength_rule_from_string(prm.get("yield"), "bond_rules/yield");
  prm.leave_subsection();
  prm.enter_subsection("solver");
  o.bond_model = bond_model_from_string(prm.get("bond_model"));
  o.influence_function = influence_function_from_string(prm.get("influence_function"));
  o.micromodulus_exponent = prm.get_double("micromodulus_exponent");
  o.safety_factor = prm.get_double("safety_factor");
  if (speed_and_end_time) pb.end_time = prm.get_double("end_time");
  o.max_speed = prm.get_double("max_speed");
  s.threads = prm.get_integer("threads");
  pb.max_energy_growth = prm.get_double("max_energy_growth");
  prm.leave_subsection();
  prm.enter_subsection("contact");
  o.contact.enabled = prm.get_bool("enabled");
  o.contact.distance_factor = prm.get_double("distance_factor");
  o.contact.max_distance_factor = prm.get_double("max_distance_factor");
  o.contact.contact_factor = prm.get_double("contact_factor");
  o.contact.skin_factor = prm.get_double("skin_factor");
  o.contact.max_travel_fraction = prm.get_double("max_travel_fraction");
  prm.leave_subsection();
  prm.enter_subsection("spall");
  pb.spall_rear_fraction = prm.get_double("rear_fraction");
  pb.spall_speed_excess = prm.get_double("speed_excess");
  pb.spall_damage_threshold = prm.get_double("damage_threshold");
  prm.leave_subsection();
  prm.enter_subsection("tracers");
  pb.threshold_fraction = prm.get_double("threshold_fraction");
  pb.section_threshold_fraction = prm.get_double("section_threshold_fraction");
  pb.fit_from = prm.get_double("fit_from");
  pb.fit_to = prm.get_double("fit_to");
  std::string pts = prm.get("extra_points");
  std::replace(pts.begin(), pts.end(), '|', ';'); // '|' also separates (shell- and CMake-safe)
  for (const auto& item : dealii::Utilities::split_string_list(pts, ';'))
    if (!item.empty()) s.extra_points.push_back(parse3(item, "tracers/extra_points"));
  prm.leave_subsection();
  o.validate();
  require_in_range("tracers/fit_to", pb.fit_to, pb.fit_from, 1., true);
  if (!paper_bodies) return s; // a problem of the user's own (problem_parameters.h)
  {
    // the spacing is what the user changed when it does not fit the bodies: name it
    double hmax = 10.;
    for (int a = 0; a < 3; ++a) {
      require_in_range("geometry/impactor_size", isz[a], 0., 10., true);
      require_in_range("geometry/column_size", csz[a], 0., 10., true);
      hmax = std::min({hmax, isz[a] / 2., csz[a] / 4.});
    }
    if (!(o.spacing <= hmax))
      throw InvalidParameter("discretization/spacing", format_double(o.spacing),
                             "(0, " + format_double(hmax) +
                                 "] (at least 2 spacings across the impactor and 4 across the "
                                 "column, geometry/*_size)");
  }
  for (int a = 0; a < 3; ++a) {
    require_in_range("geometry/impactor_size", isz[a], 2. * o.spacing, 10., false);
    require_in_range("geometry/column_size", csz[a], 4. * o.spacing, 10., false);
  }
  // A body holds round(size / h) cells per axis, so its lattice may be longer than the size
  // asked for (5 mm at h = 2 mm: 3 cells, 6 mm). Place the impactor by its lattice: its cells
  // end where the column's begin (facing nodes one spacing apart) and it is centred on the
  // column's cross-section. Placing it by the nominal size made the two lattices overlap by
  // half a cell at 2 mm, and at 4000 m/s a node landed exactly on a column node (NaN).
  std::array<double, 3> ilat{}, clat{};
  for (int a = 0; a < 3; ++a) {
    ilat[a] = double(std::max<long long>(1, std::llround(isz[a] / o.spacing))) * o.spacing;
    clat[a] = double(std::max<long long>(1, std::llround(csz[a] / o.spacing))) * o.spacing;
  }
  const double yc = 0.5 * clat[1], zc = 0.5 * clat[2];
  pb.bodies = {{"impactor", steel, {-ilat[0], yc - 0.5 * ilat[1], zc - 0.5 * ilat[2]}, ilat, {}},
               {"column", granite, {0., 0., 0.}, clat, {0., 0., 0.}}};
  pb.target_body = 1;
  set_impact_speed(pb, speed);
  if (speed_and_end_time) pb.validate();
  return s;
}

std::uint64_t fnv(const std::string& t) {
  return fnv1a(t);
}

std::string fmt(double v, int p) {
  std::ostringstream os;
  os << std::setprecision(p) << v;
  return os.str();
}

} // namespace periscale::workflows

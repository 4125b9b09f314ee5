// Reading the `problem` section and its named sections (problem_parameters.h;
// docs/problem-files.md); problem_declarations.cc declares them.
#include "periscale/workflows/problem_parameters.h"

#include "periscale/core/errors.h"
#include "periscale/peridynamics/heterogeneity.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/impact_parameters.h"
#include "periscale/workflows/random_field_parameters.h"
#include "problem_sections.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <regex>
#include <set>
#include <sstream>

namespace periscale::workflows {

using namespace periscale::peridynamics;
namespace P = dealii::Patterns;
using dealii::ParameterHandler;
using problem_detail::kinds;
using problem_detail::label_materials;
using problem_detail::names_of;
using problem_detail::section;
using problem_detail::voxel_shape;

namespace {

// an optional number of a named section ("" -> fallback)
double number_or(ParameterHandler& prm, const std::string& key, const std::string& where,
                 double fallback, double lo, double hi, bool lo_open) {
  const std::string v = prm.get(key);
  if (v.empty()) return fallback;
  double x = NAN;
  try {
    std::size_t used = 0;
    x = std::stod(v, &used);
    if (used != v.size()) x = NAN;
  } catch (const std::exception&) {
  }
  if (!std::isfinite(x))
    throw InvalidParameter(where, v,
                           "a number in " + std::string(lo_open ? "(" : "[") + format_double(lo) +
                               ", " + format_double(hi) + "]");
  require_in_range(where, x, lo, hi, lo_open, false);
  return x;
}

std::array<double, 3> unit_or_error(const std::array<double, 3>& v, const std::string& where,
                                    const std::string& text) {
  const double n = std::hypot(v[0], v[1], v[2]);
  if (!(n > 0.)) throw InvalidParameter(where, text, "a nonzero direction x, y, z");
  return v;
}

struct Reader {
  ParameterHandler& prm;
  std::filesystem::path base;
  std::map<std::string, std::size_t> body_index;
  std::vector<std::string> shape_names;
  std::map<std::string, Shape> shapes;      // resolved
  std::set<std::string> resolving;          // cycle check
  std::vector<Heterogeneity> heterogeneity; // per body, in parse order
  std::vector<std::vector<std::pair<std::int32_t, Material>>> label_materials; // per body

  // The geometry of the current section; `where` is its path ("shape: hole").
  Shape geometry(const std::string& where) {
    const std::string kind = prm.get("shape");
    Shape s;
    if (kind == "box") {
      s = Shape::box(parse3(prm.get("corner"), where + "/corner"),
                     parse3(prm.get("size"), where + "/size"));
    } else if (kind == "cylinder") {
      const auto axis = parse3(prm.get("axis"), where + "/axis");
      s = Shape::cylinder(parse3(prm.get("centre"), where + "/centre"),
                          unit_or_error(axis, where + "/axis", prm.get("axis")),
                          prm.get_double("radius"), prm.get_double("length"));
    } else if (kind == "sphere") {
      s = Shape::sphere(parse3(prm.get("centre"), where + "/centre"), prm.get_double("radius"));
    } else if (kind == "voxels") {
      s = voxel_shape(prm, base, where);
    } else {
      const auto names = split_list(prm.get("parts"));
      if (names.empty() || (kind == "difference" && names.size() < 2))
        throw InvalidParameter(where + "/parts", prm.get("parts"),
                               kind == "union" ? "one or more shape: names (problem/shapes)"
                                               : "two or more shape: names: the first minus "
                                                 "the others");
      const std::string leaf_where = where; // (prm leaves and re-enters below)
      std::vector<Shape> parts;
      for (const auto& n : names) parts.push_back(named_shape(n, leaf_where + "/parts"));
      if (kind == "union") {
        s = Shape::union_of(std::move(parts));
      } else {
        Shape first = parts.front();
        parts.erase(parts.begin());
        s = Shape::difference(std::move(first), std::move(parts));
      }
    }
    validate(s, where);
    return s;
  }

  // A shape: section by name (from any section: prm is left at the top level and restored).
  Shape named_shape(const std::string& name, const std::string& entry) {
    if (std::find(shape_names.begin(), shape_names.end(), name) == shape_names.end())
      throw InvalidParameter(entry, name,
                             "a name listed in problem/shapes (" +
                                 (shape_names.empty() ? std::string("none") : join(shape_names)) +
                                 ")");
    if (auto it = shapes.find(name); it != shapes.end()) return it->second;
    if (!resolving.insert(name).second)
      throw InvalidParameter(entry, name, "shapes that do not contain themselves",
                             "the parts of shape: " + name + " lead back to it");
    // named sections are entered from the top level: leave the caller's, come back after
    const std::vector<std::string> path = stack;
    while (!stack.empty()) leave();
    enter(section("shape", name));
    Shape s = geometry(section("shape", name));
    leave();
    for (const auto& p : path) enter(p);
    resolving.erase(name);
    shapes[name] = s;
    return s;
  }

  std::vector<std::string> stack; // the sections entered through enter()
  void enter(const std::string& s) {
    prm.enter_subsection(s);
    stack.push_back(s);
  }
  void leave() {
    prm.leave_subsection();
    stack.pop_back();
  }

  static std::string join(const std::vector<std::string>& v) {
    std::string o;
    for (const auto& x : v) o.append(o.empty() ? "" : ", ").append(x);
    return o;
  }

  int body_or_all(const std::string& value, const std::string& entry) const {
    if (value.empty()) return -1;
    const auto it = body_index.find(value);
    if (it == body_index.end()) {
      std::vector<std::string> names;
      for (const auto& [n, i] : body_index) names.push_back(n);
      throw InvalidParameter(entry, value, "a name listed in problem/bodies (" + join(names) + ")");
    }
    return int(it->second);
  }
};

TimeFunction parse_time_function(const std::string& text, const std::string& where,
                                 const std::filesystem::path& base) {
  std::istringstream in(text);
  std::string kind;
  in >> kind;
  TimeFunction f;
  const std::string allowed = "constant | ramp T0 T1 | table FILE.csv";
  if (kind == "constant") {
    std::string rest;
    if (in >> rest) throw InvalidParameter(where, text, allowed);
  } else if (kind == "ramp") {
    f.kind = TimeFunctionKind::ramp;
    std::string a, b, rest;
    if (!(in >> a >> b) || (in >> rest)) throw InvalidParameter(where, text, allowed);
    try {
      f.t0 = std::stod(a), f.t1 = std::stod(b);
    } catch (const std::exception&) {
      throw InvalidParameter(where, text, "ramp T0 T1 with times T0 < T1 [s]");
    }
  } else if (kind == "table") {
    f.kind = TimeFunctionKind::table;
    std::string file;
    std::getline(in >> std::ws, file);
    if (file.empty()) throw InvalidParameter(where, text, allowed);
    std::filesystem::path path(file);
    if (path.is_relative()) path = base / path;
    std::ifstream csv(path);
    if (!csv)
      throw InvalidParameter(where, text, "a readable CSV file", path.string() + " not found");
    std::string line;
    for (int lineno = 1; std::getline(csv, line); ++lineno) {
      if (line.empty() || line[0] == '#') continue;
      std::replace(line.begin(), line.end(), ',', ' ');
      std::istringstream ls(line);
      std::string ta, fa;
      ls >> ta >> fa;
      if (ta.empty()) continue;
      double t = NAN, v = NAN;
      try {
        t = std::stod(ta), v = std::stod(fa);
      } catch (const std::exception&) {
        if (f.times.empty() && lineno == 1) continue; // a header line
        throw InvalidParameter(where, text, "a CSV of two numbers per line (t [s], f)",
                               path.string() + ":" + std::to_string(lineno) + ": '" + line + "'");
      }
      f.times.push_back(t);
      f.values.push_back(v);
    }
  } else {
    throw InvalidParameter(where, text, allowed);
  }
  f.validate(where);
  return f;
}

} // namespace

double CrackTipProbe::tip(const std::vector<double>& pts, std::size_t* count) const {
  const double d[3] = {to[0] - from[0], to[1] - from[1], to[2] - from[2]};
  const double L = std::hypot(d[0], d[1], d[2]);
  double best = NAN;
  std::size_t n = 0;
  for (std::size_t k = 0; k + 3 <= pts.size(); k += 3) {
    const double r[3] = {pts[k] - from[0], pts[k + 1] - from[1], pts[k + 2] - from[2]};
    const double s = (r[0] * d[0] + r[1] * d[1] + r[2] * d[2]) / L;
    const double q[3] = {r[0] - s * d[0] / L, r[1] - s * d[1] / L, r[2] - s * d[2] / L};
    if (s < 0. || s > L || std::hypot(q[0], q[1], q[2]) > 0.5 * width) continue;
    ++n;
    if (!(s <= best)) best = s; // (NaN first)
  }
  if (count) *count = n;
  return best;
}

Material table1_material(const std::string& preset, const std::string& where) {
  // the round trip through the text the impact workflow's sections default to (declare_material:
  // std::to_string, and 12 digits for G and the yield ratio), so that a problem file that poses
  // the paper's problem gives the default run bit for bit
  const auto txt = [](double v) { return std::stod(std::to_string(v)); };
  const auto num12 = [](double v) {
    std::ostringstream o;
    o << std::setprecision(12) << v;
    return std::stod(o.str());
  };
  Material base;
  double c = 0.;
  if (preset == "westerly_granite") {
    base = Material::westerly_granite(), c = 3750.;
  } else if (preset == "steel_4340") {
    base = Material::steel_4340(), c = 3212.;
  } else {
    throw InvalidParameter(where, preset, "westerly_granite, steel_4340 or custom");
  }
  Material m = Material::from_sound_speed(base.name, txt(base.density), txt(c),
                                          txt(base.yield_strength), txt(base.critical_stretch));
  m.shear_modulus = num12(base.shear_modulus);
  m.compressive_yield_ratio = num12(base.compressive_yield_ratio);
  return m;
}

namespace {

BodySpec parse_body(Reader& r, const std::string& name, double h) {
  const std::string where = section("body", name);
  ParameterHandler& prm = r.prm;
  r.enter(where);
  BodySpec b;
  b.name = name;
  const std::string preset = prm.get("material");
  const bool custom = preset == "custom";
  const Material base = custom ? Material{} : table1_material(preset, where + "/material");
  const auto need = [&](const std::string& key) {
    if (custom && prm.get(key).empty())
      throw InvalidParameter(where + "/" + key, "", "a value (material = custom)");
  };
  for (const char* key :
       {"density", "bulk_sound_speed", "yield_strength", "critical_stretch", "shear_modulus"})
    need(key);
  const double c0 = custom ? 0. : std::sqrt(base.bulk_modulus / base.density);
  const double rho = number_or(prm, "density", where + "/density", base.density, 0., 1e5, true);
  const double c =
      number_or(prm, "bulk_sound_speed", where + "/bulk_sound_speed", c0, 0., 1e5, true);
  const double Y = number_or(prm, "yield_strength", where + "/yield_strength", base.yield_strength,
                             0., 1e15, true);
  const double s0 = number_or(prm, "critical_stretch", where + "/critical_stretch",
                              base.critical_stretch, 0., 10., true);
  const double G =
      number_or(prm, "shear_modulus", where + "/shear_modulus", base.shear_modulus, 0., 1e15, true);
  const double ratio = number_or(prm, "compressive_yield_ratio", where + "/compressive_yield_ratio",
                                 custom ? 1. : base.compressive_yield_ratio, 0., 1e6, true);
  // a preset untouched keeps its modulus bit for bit (c0 above is rounded)
  const bool same_modulus =
      !custom && prm.get("density").empty() && prm.get("bulk_sound_speed").empty();
  b.material = same_modulus ? base : Material::from_sound_speed(name, rho, c, Y, s0);
  b.material.name = custom ? name : base.name;
  b.material.yield_strength = Y;
  b.material.critical_stretch = s0;
  b.material.shear_modulus = G;
  b.material.compressive_yield_ratio = ratio;
  b.material.validate(where);
  b.velocity = parse3(prm.get("velocity"), where + "/velocity");
  Heterogeneity het;
  het.node_perturbation = prm.get_double("node_perturbation");
  if (prm.get("random_property") != "none") {
    PropertyFieldSpec f;
    f.property = node_property_names.parse(prm.get("random_property"), where + "/random_property");
    f.hdf5_file = prm.get("random_hdf5_file");
    if (!f.hdf5_file.empty() && std::filesystem::path(f.hdf5_file).is_relative())
      f.hdf5_file = (r.base / f.hdf5_file).string();
    f.hdf5_dataset = prm.get("random_hdf5_dataset");
    CorrelationParameters cp;
    cp.parse(prm, where + "/");
    MarginalParameters mp;
    mp.parse(prm, where + "/");
    if (cp.cases.size() != 1)
      throw InvalidParameter(where + "/correlation/alpha", std::to_string(cp.cases.size()),
                             "one exponent");
    f.correlation = cp.cases[0];
    f.marginal = mp.marginal;
    f.correlated = mp.correlated;
    f.fluctuation_divisor = mp.fluctuation_divisor;
    f.parameter_section = where;
    f.validate(where);
    het.fields.push_back(f);
  }
  r.heterogeneity.push_back(het);
  const std::string kind = prm.get("shape");
  Shape s = r.geometry(where);
  r.label_materials.push_back(
      label_materials(prm, where, kind == "voxels", b.material.compressive_yield_ratio));
  const auto bb = bounding_box(s);
  const std::string extent_key = kind == "box"                             ? "size"
                                 : kind == "union" || kind == "difference" ? "parts"
                                                                           : "radius";
  for (int d = 0; d < 3; ++d)
    if (!(bb[1][d] - bb[0][d] >= h))
      throw InvalidParameter(where + "/" + extent_key, prm.get(extent_key),
                             "a body at least one spacing (" + format_double(h) +
                                 " m) across in x, y and z");
  if (kind == "box") {
    b.corner = s.corner, b.size = s.size; // a plain box body: the paper's path, bit for bit
  } else {
    b.shape = s;
  }
  r.leave();
  return b;
}

// The box a body's lattice fills {min, max} [m]: its shape's bounding box (or its box), with
// round(size / h) cells of h per axis from the corner, as the Lattice builds it.
std::array<std::array<double, 3>, 2> lattice_box(const BodySpec& b, double h) {
  std::array<std::array<double, 3>, 2> bb =
      b.shape ? bounding_box(*b.shape)
              : std::array<std::array<double, 3>, 2>{
                    {b.corner,
                     {b.corner[0] + b.size[0], b.corner[1] + b.size[1], b.corner[2] + b.size[2]}}};
  for (int d = 0; d < 3; ++d)
    bb[1][d] =
        bb[0][d] + double(std::max<long long>(1, std::llround((bb[1][d] - bb[0][d]) / h))) * h;
  return bb;
}

// into up.boundaries (a prescribed motion) or up.loads (a traction or body force)
void parse_boundary(Reader& r, const std::string& name, UserProblem& up, double h) {
  const std::string where = section("boundary", name);
  ParameterHandler& prm = r.prm;
  r.enter(where);
  PrescribedMotion c;
  c.name = name;
  const std::string region = prm.get("region");
  std::istringstream in(region);
  std::string how, a, of, target, rest;
  in >> how >> a;
  const std::string allowed = "'body NAME', 'face F of NAME' (F: -x, +x, -y, +y, -z, +z) or "
                              "'shape NAME'";
  if (how == "body" && !a.empty() && !(in >> rest)) {
    c.body = r.body_or_all(a, where + "/region");
    const auto& b = up.bodies[std::size_t(c.body)];
    const auto bb = lattice_box(b, h);
    std::array<double, 3> lo{}, sz{};
    for (int d = 0; d < 3; ++d) lo[d] = bb[0][d] - h, sz[d] = bb[1][d] - bb[0][d] + 2. * h;
    c.region = Shape::box(lo, sz);
  } else if (how == "face" && (in >> of >> target) && of == "of" && !(in >> rest)) {
    static const std::map<std::string, std::pair<int, int>> faces{{"-x", {0, -1}}, {"+x", {0, 1}},
                                                                  {"-y", {1, -1}}, {"+y", {1, 1}},
                                                                  {"-z", {2, -1}}, {"+z", {2, 1}}};
    const auto f = faces.find(a);
    if (f == faces.end()) throw InvalidParameter(where + "/region", region, allowed);
    c.body = r.body_or_all(target, where + "/region");
    const auto& b = up.bodies[std::size_t(c.body)];
    // the body's lattice box: n = round(size / h) cells from the corner (as the Lattice)
    const auto bb = lattice_box(b, h);
    const std::array<double, 3> lo = bb[0], hi = bb[1];
    const int ax = f->second.first;
    std::array<double, 3> corner{}, size{};
    for (int d = 0; d < 3; ++d) corner[d] = lo[d] - 0.5 * h, size[d] = hi[d] - lo[d] + h;
    // the outermost layer: its nodes lie h/2 inside the face, the next layer's 3h/2
    corner[ax] = f->second.second < 0 ? lo[ax] : hi[ax] - h;
    size[ax] = h;
    c.region = Shape::box(corner, size);
  } else if (how == "shape" && !a.empty() && !(in >> rest)) {
    c.region = r.named_shape(a, where + "/region");
    c.body = r.body_or_all(prm.get("body"), where + "/body");
  } else {
    throw InvalidParameter(where + "/region", region, allowed);
  }
  const std::string kind = prm.get("kind");
  if (kind == "fixed") {
    c.kind = PrescribedKind::velocity;
    c.constrained = {true, true, true};
    c.value = {0., 0., 0.};
  } else {
    c.kind = kind == "velocity" ? PrescribedKind::velocity : PrescribedKind::displacement;
    const std::string v = prm.get("prescribed");
    const auto items = split_list(v);
    const std::string what = kind == "velocity"       ? "[m/s]"
                             : kind == "displacement" ? "[m]"
                             : kind == "traction"     ? "[Pa]"
                                                      : "[N/m^3]";
    if (items.size() != 3)
      throw InvalidParameter(where + "/prescribed", v,
                             "three components x, y, z " + what + ", each a number or '-' (free)");
    bool any = false;
    for (std::size_t d = 0; d < 3; ++d) {
      c.constrained[d] = items[d] != "-";
      any = any || c.constrained[d];
      if (!c.constrained[d]) continue;
      try {
        std::size_t used = 0;
        c.value[d] = std::stod(items[d], &used);
        if (used != items[d].size() || !std::isfinite(c.value[d])) throw std::invalid_argument("");
      } catch (const std::exception&) {
        throw InvalidParameter(where + "/prescribed", v,
                               "three components x, y, z " + what +
                                   ", each a finite number or '-' (free)");
      }
    }
    if (!any)
      throw InvalidParameter(where + "/prescribed", v, "at least one constrained component",
                             "'-' everywhere constrains nothing");
  }
  c.time_function = parse_time_function(prm.get("time_function"), where + "/time_function", r.base);
  if (kind == "traction" || kind == "body_force") {
    AppliedLoad l;
    l.name = name;
    l.region = c.region;
    l.body = c.body;
    l.kind = kind == "traction" ? LoadKind::traction : LoadKind::body_force;
    for (std::size_t d = 0; d < 3; ++d) l.value[d] = c.constrained[d] ? c.value[d] : 0.;
    l.time_function = c.time_function;
    l.validate(where);
    up.loads.push_back(l);
  } else {
    c.validate(where);
    up.boundaries.push_back(c);
  }
  r.leave();
}

PreCrack parse_crack(Reader& r, const std::string& name) {
  const std::string where = section("crack", name);
  ParameterHandler& prm = r.prm;
  r.enter(where);
  PreCrack c;
  c.name = name;
  c.point = parse3(prm.get("point"), where + "/point");
  c.normal = unit_or_error(parse3(prm.get("normal"), where + "/normal"), where + "/normal",
                           prm.get("normal"));
  c.thickness = prm.get_double("thickness");
  c.closed = prm.get_bool("closed");
  c.body = r.body_or_all(prm.get("body"), where + "/body");
  if (!prm.get("extent").empty()) c.extent = r.named_shape(prm.get("extent"), where + "/extent");
  r.leave();
  return c;
}

void parse_probe(Reader& r, const std::string& name, UserProblem& up) {
  const std::string where = section("probe", name);
  ParameterHandler& prm = r.prm;
  r.enter(where);
  const std::string kind = prm.get("kind");
  const auto p = parse3(prm.get("point"), where + "/point");
  if (kind == "point") {
    up.points.push_back({name, p});
    up.point_probe_of.push_back(name);
  } else if (kind == "line") {
    const auto q = parse3(prm.get("to"), where + "/to");
    const long n = prm.get_integer("count");
    for (long k = 0; k < n; ++k) {
      const double t = double(k) / double(n - 1);
      up.points.push_back(
          {name + "_" + std::to_string(k),
           {p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2])}});
      up.point_probe_of.push_back(name);
    }
  } else if (kind == "crack_tip") {
    CrackTipProbe c;
    c.name = name;
    c.from = p;
    c.to = parse3(prm.get("to"), where + "/to");
    const double L = std::hypot(c.to[0] - p[0], c.to[1] - p[1], c.to[2] - p[2]);
    if (!(L > 0.))
      throw InvalidParameter(where + "/to", prm.get("to"), "a point other than `point`");
    c.width = prm.get_double("width");
    up.crack_tips.push_back(c);
  } else {
    PlaneProbe pl;
    pl.name = name;
    pl.point = p;
    pl.normal = unit_or_error(parse3(prm.get("normal"), where + "/normal"), where + "/normal",
                              prm.get("normal"));
    pl.body = r.body_or_all(prm.get("body"), where + "/body");
    up.planes.push_back(pl);
  }
  r.leave();
}

} // namespace

namespace {
// The declared entry an error belongs to: "boundary: push/time_function/ramp_end" (the library's
// name of a part of the time function) belongs to "boundary: push/time_function", so that the
// message says where the value was set.
std::string declared_entry(const std::string& path) {
  const auto tf = path.find("/time_function/");
  return tf == std::string::npos ? path : path.substr(0, tf + 14);
}
UserProblem parse_sections(Reader& r, const std::filesystem::path& base_dir);
} // namespace

UserProblem parse_user_problem(ParameterHandler& prm, const std::filesystem::path& base_dir) {
  Reader r{prm, base_dir, {}, {}, {}, {}, {}, {}, {}};
  try {
    return parse_sections(r, base_dir);
  } catch (const InvalidParameter& e) {
    while (!r.stack.empty()) r.leave();
    throw e.renamed(declared_entry(e.parameter()));
  }
}

std::string problem_entry(const UserProblem& up, const std::string& parameter) {
  const auto starts = [&](const std::string& name) {
    return parameter.size() > name.size() && parameter.compare(0, name.size() + 1, name + "/") == 0;
  };
  for (const auto& b : up.bodies)
    if (starts(b.name)) return section("body", parameter);
  for (const auto& c : up.boundaries)
    if (starts(c.name)) return section("boundary", parameter);
  for (const auto& l : up.loads)
    if (starts(l.name)) return section("boundary", parameter);
  return parameter;
}

namespace {
UserProblem parse_sections(Reader& r, const std::filesystem::path&) {
  ParameterHandler& prm = r.prm;
  r.enter("problem");
  std::map<std::string, std::vector<std::string>> names;
  for (const auto& k : kinds)
    names[k.prefix] = names_of(prm.get(k.list), std::string("problem/") + k.list);
  UserProblem up;
  up.history_samples = std::size_t(prm.get_integer("history_samples"));
  up.seed = std::uint64_t(std::stoull(prm.get("seed")));
  r.leave();
  r.enter("discretization");
  const double h = prm.get_double("spacing");
  r.leave();
  r.shape_names = names["shape"];
  for (const auto& n : names["body"]) {
    r.body_index[n] = up.bodies.size();
    up.bodies.push_back(parse_body(r, n, h));
  }
  for (const auto& n : names["shape"]) r.named_shape(n, "problem/shapes"); // each checked
  // bodies whose nodes come closer than a spacing are refused here, naming both; their boxes
  // may overlap (a sphere in a hole): each body fills its own box, its nodes inside its shape
  if (const auto clash = bodies_too_close(up.bodies, h))
    throw InvalidParameter(section("body", up.bodies[clash->body].name) + "/shape",
                           "overlaps body " + up.bodies[clash->other].name,
                           "bodies whose nodes lie at least one spacing apart",
                           "two of their nodes are " + format_double(clash->distance) +
                               " m apart at the spacing " + format_double(h) +
                               " m (a body's nodes: the cell centres of its bounding box, "
                               "rounded to whole spacings, inside its shape)");
  for (const auto& n : names["boundary"]) parse_boundary(r, n, up, h);
  for (const auto& n : names["crack"]) up.cracks.push_back(parse_crack(r, n));
  for (const auto& n : names["probe"]) parse_probe(r, n, up);
  up.heterogeneity = r.heterogeneity;
  up.label_materials = r.label_materials;
  return up;
}
} // namespace

} // namespace periscale::workflows

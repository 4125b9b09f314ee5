#include "bounds_setup.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/randomfields/rng.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <tuple>

namespace periscale::workflows::bounds {

using namespace periscale::homogenization;

namespace {
double available_memory_bytes() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  double kb = 0.;
  while (in >> key >> kb) {
    if (key == "MemAvailable:") return kb * 1024.;
    in.ignore(256, '\n');
  }
  return 8e9; // not Linux: assume a modest machine
}

// Phase table CSV (microstructure/phase_table): errors name the file and line.
std::vector<Phase> read_phase_table(const std::string& file) {
  const std::string par = "microstructure/phase_table";
  std::ifstream in(file);
  if (!in) throw InvalidParameter(par, file, "a readable CSV file");
  const std::string header = "phase,name,bulk_modulus_Pa,shear_modulus_Pa,conductivity,"
                             "density_kg_m3";
  std::vector<Phase> phases;
  std::string line;
  bool seen_header = false;
  for (int no = 1; std::getline(in, line); ++no) {
    line.erase(std::remove(line.begin(), line.end(), '\r'), line.end());
    line.erase(std::remove(line.begin(), line.end(), ' '), line.end());
    if (line.empty() || line[0] == '#') continue;
    const std::string where = file + ":" + std::to_string(no);
    if (!seen_header) {
      if (line != header) throw InvalidParameter(par, where, "the header line '" + header + "'");
      seen_header = true;
      continue;
    }
    std::vector<std::string> c;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) c.push_back(x);
    if (c.size() != 6)
      throw InvalidParameter(par, where, "6 comma-separated values (" + header + ")",
                             std::to_string(c.size()) + " values");
    if (c[0] != std::to_string(phases.size()))
      throw InvalidParameter(par, where,
                             "phase id " + std::to_string(phases.size()) +
                                 " (ids in order from 0, one row each)",
                             "phase id '" + c[0] + "'");
    Phase ph;
    ph.name = c[1];
    double* targets[4] = {&ph.bulk_modulus, &ph.shear_modulus, &ph.conductivity, &ph.density};
    const char* names[4] = {"bulk_modulus_Pa", "shear_modulus_Pa", "conductivity", "density_kg_m3"};
    for (int k = 0; k < 4; ++k) {
      char* end = nullptr;
      const double v = std::strtod(c[std::size_t(k + 2)].c_str(), &end);
      if (end == c[std::size_t(k + 2)].c_str() || *end != '\0' || !std::isfinite(v) || !(v > 0.) ||
          !(v < 1e300))
        throw InvalidParameter(par, where, std::string(names[k]) + " a number in (0, 1e300)",
                               "'" + c[std::size_t(k + 2)] + "'");
      *targets[k] = v;
    }
    phases.push_back(ph);
  }
  if (!seen_header || phases.empty())
    throw InvalidParameter(par, file, "the header line '" + header + "' and one row per phase");
  return phases;
}

} // namespace

namespace {

// microstructure/*: the type, the two generated phases (phase 1 = phase 0 x contrast) and the
// file entries
void read_microstructure(dealii::ParameterHandler& prm, BoundsSetup& su) {
  prm.enter_subsection("microstructure");
  su.type = prm.get("type");
  su.dim = prm.get_integer("dim");
  su.p = prm.get_double("volume_fraction");
  su.contrast = prm.get_double("contrast");
  su.ppg = std::size_t(prm.get_integer("pixels_per_grain"));
  Phase& a = su.a;
  a.name = "phase0";
  a.conductivity = prm.get_double("phase0_conductivity");
  a.bulk_modulus = prm.get_double("phase0_bulk_modulus");
  a.shear_modulus = prm.get_double("phase0_shear_modulus");
  su.gpw = prm.get_double("grains_per_window");
  su.h5file = prm.get("hdf5_file");
  su.h5set = prm.get("hdf5_dataset");
  su.table_file = prm.get("phase_table");
  prm.leave_subsection();
  const double contrast = su.contrast;
  // validated under the entry names, so the error points at the line that set them
  require_in_range("microstructure/phase0_conductivity", a.conductivity, 0., INFINITY, true);
  require_in_range("microstructure/phase0_bulk_modulus", a.bulk_modulus, 0., INFINITY, true);
  require_in_range("microstructure/phase0_shear_modulus", a.shear_modulus, 0., INFINITY, true);
  require_in_range("microstructure/contrast", contrast, 0., INFINITY, true);
  Phase& b = su.b;
  b = a;
  b.name = "phase1";
  b.conductivity *= contrast;
  b.bulk_modulus *= contrast;
  b.shear_modulus *= contrast;
  // phase 1 = phase 0 x contrast: both must be finite (checked here, before any window)
  for (const auto& [key, v0, v1] : {std::tuple{"conductivity", a.conductivity, b.conductivity},
                                    std::tuple{"bulk_modulus", a.bulk_modulus, b.bulk_modulus},
                                    std::tuple{"shear_modulus", a.shear_modulus, b.shear_modulus}})
    if (!std::isfinite(v1) || !(v1 > 0.) || !(v1 < 1e300))
      throw InvalidParameter(std::string("microstructure/phase0_") + key, format_double(v0),
                             "a value whose phase-1 counterpart (x microstructure/contrast = " +
                                 format_double(contrast) + ") stays in (0, 1e300)");
}

// study/*: deltas, sampling, physics, BCs; returns study/antithetic as given
std::string read_study(dealii::ParameterHandler& prm, const WindowEnsemble& ensemble,
                       BoundsSetup& su) {
  prm.enter_subsection("study");
  su.deltas = ensemble.deltas;
  su.N = ensemble.realizations;
  su.target_ci = prm.get_double("target_ci_fraction");
  su.N_max = std::size_t(prm.get_integer("max_realizations"));
  su.batch = std::size_t(prm.get_integer("batch"));
  const std::string antithetic_choice = prm.get("antithetic");
  su.seed = ensemble.seed;
  for (const auto& s : split_list(prm.get("physics")))
    su.physics.push_back(physics_names.parse(s, "study/physics"));
  prm.leave_subsection();
  for (const auto& s : ensemble.boundary_conditions)
    su.bcs.push_back(boundary_condition_names.parse(s, "study/boundary_conditions"));
  std::vector<std::string> ps;
  for (auto ph : su.physics) ps.push_back(to_string(ph));
  require_nonempty("study/physics", ps.size(), "scalar, elasticity");
  require_distinct("study/physics", ps);
  return antithetic_choice;
}

// window/*: the solver options; returns window/max_memory_gb
double read_window(dealii::ParameterHandler& prm, BoundsSetup& su) {
  WindowOptions& wo = su.wo;
  prm.enter_subsection("window");
  wo.elements_per_pixel = prm.get_integer("elements_per_pixel");
  wo.solver = linear_solver_names.parse(prm.get("solver"), "window/solver");
  wo.direct_max_dofs = std::size_t(prm.get_integer("direct_max_dofs"));
  su.distributed = prm.get_bool("distributed");
  const double max_window_memory_gb = prm.get_double("max_memory_gb");
  if (su.distributed && wo.solver == LinearSolver::direct)
    throw InvalidParameter("window/solver", "direct",
                           "automatic|cg_amg when window/distributed = true");
  prm.leave_subsection();
  return max_window_memory_gb;
}

// Phases and the volume fractions the classical bounds and naive averages use: nominal
// {1 - p, p} for generated two-phase media, the file's own fractions for type = hdf5 (whose
// one window is delta 0 and whose dimension is the file array's rank).
void read_phases(App& app, BoundsSetup& su) {
  const auto& [type, p, h5file, h5set, table_file] =
      std::tie(su.type, su.p, su.h5file, su.h5set, su.table_file);
  auto& phases = su.phases;
  phases = {su.a, su.b};
  su.fractions = {1. - p, p};
  if (!table_file.empty() && type != "hdf5")
    throw InvalidParameter("microstructure/phase_table", table_file,
                           "empty unless microstructure/type = hdf5");
  if (type != "hdf5") return;
  if (h5file.empty()) throw InvalidParameter("microstructure/hdf5_file", "", "a file");
  if (app.origin("microstructure/volume_fraction") != "default")
    throw InvalidParameter("microstructure/volume_fraction", format_double(p),
                           "unset for type = hdf5 (the file's own volume fractions are used)");
  if (!table_file.empty()) phases = read_phase_table(table_file);
  su.deltas = {0};
  // more ids than phases: say which parameter supplies the phases (not a file error)
  {
    const auto ids = h5::File::open_read(h5file).read_doubles(h5set);
    double top = 0.;
    for (double v : ids)
      if (std::isfinite(v) && v == std::floor(v) && v < 1e9) top = std::max(top, v);
    if (top >= double(phases.size()) && top < 1e9)
      throw InvalidParameter("microstructure/phase_table", table_file,
                             "a phase table with a row for every id 0.." +
                                 std::to_string(long(top)) + " of " + h5file + ":" + h5set,
                             table_file.empty()
                                 ? "without a table an hdf5 window has 2 phases (phase0_* and "
                                   "contrast)"
                                 : "the table has " + std::to_string(phases.size()) + " rows");
  }
  // The window's dimension is the file array's rank: every buffer below is sized from it.
  const auto probe = read_microstructure_h5(h5file, h5set, phases, 1.);
  if (probe.dim != su.dim && app.origin("microstructure/dim") != "default")
    throw InvalidParameter("microstructure/dim", std::to_string(su.dim),
                           std::to_string(probe.dim) + " (the rank of " + h5file + ":" + h5set +
                               "), or leave it unset for type = hdf5");
  su.dim = probe.dim;
  su.file_n = probe.n;
  su.fractions.assign(phases.size(), 0.);
  for (std::size_t q = 0; q < phases.size(); ++q) su.fractions[q] = probe.volume_fraction(int(q));
}

// Antithetic pairs where asked for (or auto and valid); the sampling counts in whole pairs.
void set_sampling(BoundsSetup& su, const std::string& antithetic_choice) {
  const bool pairs_valid = su.type == "checkerboard" && su.p == 0.5;
  su.antithetic = antithetic_choice == "true" || (antithetic_choice == "auto" && pairs_valid);
  if (su.antithetic && !pairs_valid)
    throw InvalidParameter("study/antithetic", "true",
                           "auto|false unless microstructure/type = checkerboard with "
                           "volume_fraction = 0.5 (the phase swap must leave the distribution "
                           "of windows unchanged)");
  if (su.N > su.N_max)
    throw InvalidParameter("study/max_realizations", std::to_string(su.N_max),
                           ">= study/realizations = " + std::to_string(su.N));
  if (su.antithetic) { // whole pairs
    su.N += su.N % 2;
    su.batch += su.batch % 2;
  }
}

// Before any work: a window must fit in memory and a polycrystal's grains in its pixels.
// bytes per dof measured with /usr/bin/time on this build (deal.II 9.4, Q1, UMFPACK up to
// direct_max_dofs, else CG + ML): 2D elasticity 1.0-1.7 kB, 3D 4.6-5.3 kB, plus ~0.2 GB.
void require_windows_fit(App& app, const BoundsSetup& su, double max_window_memory_gb, int ranks) {
  const auto& [type, dim, ppg, gpw, deltas, physics, wo, distributed, file_n, h5file] =
      std::tie(su.type, su.dim, su.ppg, su.gpw, su.deltas, su.physics, su.wo, su.distributed,
               su.file_n, su.h5file);
  double max_dofs = 0.;
  for (std::size_t d : deltas) {
    double nodes = 1.;
    for (int k = 0; k < dim; ++k)
      nodes *= (type == "hdf5" ? double(file_n[k]) : double(d) * double(ppg)) *
                   double(wo.elements_per_pixel) +
               1.;
    const bool elastic =
        std::find(physics.begin(), physics.end(), Physics::elasticity) != physics.end();
    max_dofs = std::max(max_dofs, nodes * (elastic ? dim : 1));
    if (type == "polycrystal") {
      const double grains = gpw * std::pow(double(d), dim);
      const double pixels = std::pow(double(d) * double(ppg), dim);
      if (grains > pixels)
        throw InvalidParameter(
            "microstructure/grains_per_window", std::to_string(gpw),
            "at most pixels_per_grain^dim = " + std::to_string(std::pow(double(ppg), dim)) +
                " (a grain needs at least one pixel)");
    }
  }
  const double bytes = 2e8 + max_dofs * (dim == 3 ? 5.5e3 : 2e3);
  const double per_rank = distributed ? bytes / double(ranks) + 2e8 : bytes;
  const double limit = max_window_memory_gb > 0. ? max_window_memory_gb * 1e9
                                                 : 0.9 * available_memory_bytes() / double(ranks);
  if (per_rank > limit) {
    std::ostringstream allowed, detail;
    allowed << "windows within " << limit / 1e9
            << " GB per rank (window/max_memory_gb; 0 = 90% of the available memory / ranks)";
    detail << "the largest window has " << max_dofs << " dofs and needs about " << per_rank / 1e9
           << " GB per rank; use smaller study/deltas or microstructure/pixels_per_grain, "
              "or window/distributed = true over more ranks";
    const std::string par = type == "hdf5" ? "microstructure/hdf5_file"
                            : app.origin("study/deltas") != "default"
                                ? "study/deltas"
                                : "microstructure/pixels_per_grain";
    std::string value = std::to_string(ppg);
    if (par == "study/deltas") {
      value.clear();
      for (auto d : deltas) {
        if (!value.empty()) value.push_back(',');
        value.append(std::to_string(d));
      }
    }
    throw InvalidParameter(par, type == "hdf5" ? h5file : value, allowed.str(), detail.str());
  }
}

} // namespace

BoundsSetup read_setup(App& app, const WindowEnsemble& ensemble, int ranks) {
  BoundsSetup su;
  su.plots = ensemble.plots;
  read_microstructure(app.prm, su);
  const std::string antithetic_choice = read_study(app.prm, ensemble, su);
  const double max_window_memory_gb = read_window(app.prm, su);
  read_phases(app, su);
  set_sampling(su, antithetic_choice);
  require_windows_fit(app, su, max_window_memory_gb, ranks);
  return su;
}

Microstructure window(const BoundsSetup& su, std::size_t delta, std::uint64_t r) {
  const auto& [type, dim, p, ppg, a, b, gpw, h5file, h5set, phases, seed] = std::tie(
      su.type, su.dim, su.p, su.ppg, su.a, su.b, su.gpw, su.h5file, su.h5set, su.phases, su.seed);
  const bool antithetic = su.antithetic;
  auto make_drawn = [&](std::size_t delta, std::uint64_t r) -> Microstructure {
    const std::uint64_t s = randomfields::stream_key(seed, delta, r);
    if (type == "hdf5") return read_microstructure_h5(h5file, h5set, phases, 1.);
    if (type == "checkerboard") return random_checkerboard(dim, delta, ppg, p, a, b, s);
    if (type == "polycrystal") {
      Phase ta = Phase::tantalum();
      return voronoi_polycrystal(
          dim, delta * ppg,
          std::max<std::size_t>(1, std::size_t(std::lround(gpw * std::pow(double(delta), dim)))),
          ta, s);
    }
    if (type == "inclusions")
      return random_inclusions(dim, delta * ppg, 0.5 * double(ppg), std::min(p, 0.5), a, b, s);
    return thresholded_gaussian(dim, delta * ppg, double(ppg), p, a, b, s);
  };
  // antithetic: window 2i+1 = window 2i (drawn from (seed, delta, 2i)) with phases swapped
  {
    if (!antithetic || r % 2 == 0) return make_drawn(delta, r);
    auto m = make_drawn(delta, r - 1);
    for (auto& q : m.phase) q = 1 - q;
    return m;
  };
}

} // namespace periscale::workflows::bounds

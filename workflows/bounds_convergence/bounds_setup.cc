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

BoundsSetup read_setup(App& app, const WindowEnsemble& ensemble, int ranks) {
  auto& prm = app.prm;
  prm.enter_subsection("microstructure");
  const std::string type = prm.get("type");
  int dim = prm.get_integer("dim");
  const double p = prm.get_double("volume_fraction"), contrast = prm.get_double("contrast");
  const std::size_t ppg = std::size_t(prm.get_integer("pixels_per_grain"));
  Phase a;
  a.name = "phase0";
  a.conductivity = prm.get_double("phase0_conductivity");
  a.bulk_modulus = prm.get_double("phase0_bulk_modulus");
  a.shear_modulus = prm.get_double("phase0_shear_modulus");
  const double gpw = prm.get_double("grains_per_window");
  const std::string h5file = prm.get("hdf5_file"), h5set = prm.get("hdf5_dataset");
  const std::string table_file = prm.get("phase_table");
  prm.leave_subsection();
  // validated under the entry names, so the error points at the line that set them
  require_in_range("microstructure/phase0_conductivity", a.conductivity, 0., INFINITY, true);
  require_in_range("microstructure/phase0_bulk_modulus", a.bulk_modulus, 0., INFINITY, true);
  require_in_range("microstructure/phase0_shear_modulus", a.shear_modulus, 0., INFINITY, true);
  require_in_range("microstructure/contrast", contrast, 0., INFINITY, true);
  Phase b = a;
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
  prm.enter_subsection("study");
  std::vector<std::size_t> deltas = ensemble.deltas;
  std::size_t N = ensemble.realizations;
  const double target_ci = prm.get_double("target_ci_fraction");
  const std::size_t N_max = std::size_t(prm.get_integer("max_realizations"));
  std::size_t batch = std::size_t(prm.get_integer("batch"));
  const std::string antithetic_choice = prm.get("antithetic");
  const std::uint64_t seed = ensemble.seed;
  std::vector<Physics> physics;
  for (const auto& s : split_list(prm.get("physics")))
    physics.push_back(physics_names.parse(s, "study/physics"));
  prm.leave_subsection();
  std::vector<BoundaryCondition> bcs;
  for (const auto& s : ensemble.boundary_conditions)
    bcs.push_back(boundary_condition_names.parse(s, "study/boundary_conditions"));
  {
    std::vector<std::string> ps;
    for (auto ph : physics) ps.push_back(to_string(ph));
    require_nonempty("study/physics", ps.size(), "scalar, elasticity");
    require_distinct("study/physics", ps);
  }
  WindowOptions wo;
  prm.enter_subsection("window");
  wo.elements_per_pixel = prm.get_integer("elements_per_pixel");
  wo.solver = linear_solver_names.parse(prm.get("solver"), "window/solver");
  wo.direct_max_dofs = std::size_t(prm.get_integer("direct_max_dofs"));
  const bool distributed = prm.get_bool("distributed");
  const double max_window_memory_gb = prm.get_double("max_memory_gb");
  if (distributed && wo.solver == LinearSolver::direct)
    throw InvalidParameter("window/solver", "direct",
                           "automatic|cg_amg when window/distributed = true");
  prm.leave_subsection();
  const bool plots = ensemble.plots;
  std::array<std::size_t, 3> file_n{0, 0, 0};
  // Phases and the volume fractions the classical bounds and naive averages use: nominal
  // {1 - p, p} for generated two-phase media, the file's own fractions for type = hdf5.
  std::vector<Phase> phases{a, b};
  std::vector<double> fractions{1. - p, p};
  if (!table_file.empty() && type != "hdf5")
    throw InvalidParameter("microstructure/phase_table", table_file,
                           "empty unless microstructure/type = hdf5");
  if (type == "hdf5") {
    if (h5file.empty()) throw InvalidParameter("microstructure/hdf5_file", "", "a file");
    if (app.origin("microstructure/volume_fraction") != "default")
      throw InvalidParameter("microstructure/volume_fraction", format_double(p),
                             "unset for type = hdf5 (the file's own volume fractions are used)");
    if (!table_file.empty()) phases = read_phase_table(table_file);
    deltas = {0};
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
    if (probe.dim != dim && app.origin("microstructure/dim") != "default")
      throw InvalidParameter("microstructure/dim", std::to_string(dim),
                             std::to_string(probe.dim) + " (the rank of " + h5file + ":" + h5set +
                                 "), or leave it unset for type = hdf5");
    dim = probe.dim;
    file_n = probe.n;
    fractions.assign(phases.size(), 0.);
    for (std::size_t q = 0; q < phases.size(); ++q) fractions[q] = probe.volume_fraction(int(q));
  }
  const bool antithetic = antithetic_choice == "true" ||
                          (antithetic_choice == "auto" && type == "checkerboard" && p == 0.5);
  if (antithetic && !(type == "checkerboard" && p == 0.5))
    throw InvalidParameter("study/antithetic", "true",
                           "auto|false unless microstructure/type = checkerboard with "
                           "volume_fraction = 0.5 (the phase swap must leave the distribution "
                           "of windows unchanged)");
  if (N > N_max)
    throw InvalidParameter("study/max_realizations", std::to_string(N_max),
                           ">= study/realizations = " + std::to_string(N));
  if (antithetic) { // whole pairs
    N += N % 2;
    batch += batch % 2;
  }
  // Before any work: a window must fit in memory and a polycrystal's grains in its pixels.
  // bytes per dof measured with /usr/bin/time on this build (deal.II 9.4, Q1, UMFPACK up to
  // direct_max_dofs, else CG + ML): 2D elasticity 1.0-1.7 kB, 3D 4.6-5.3 kB, plus ~0.2 GB.
  {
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

  BoundsSetup su;
  su.type = type;
  su.dim = dim;
  su.p = p;
  su.contrast = contrast;
  su.ppg = ppg;
  su.a = a;
  su.b = b;
  su.gpw = gpw;
  su.h5file = h5file;
  su.h5set = h5set;
  su.table_file = table_file;
  su.deltas = deltas;
  su.N = N;
  su.target_ci = target_ci;
  su.N_max = N_max;
  su.batch = batch;
  su.seed = seed;
  su.physics = physics;
  su.bcs = bcs;
  su.wo = wo;
  su.distributed = distributed;
  su.plots = plots;
  su.file_n = file_n;
  su.phases = phases;
  su.fractions = fractions;
  su.antithetic = antithetic;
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

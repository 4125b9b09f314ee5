// Workflow bounds_convergence (paper Sec. 3, eqs. (15)-(21), Fig. 4 analog): ensembles of
// mesoscale windows of size delta = L/d cut from random microstructures, solved under the d, t
// and dt boundary conditions; the hierarchy <S^t_delta>^-1 <= ... <= <C^d_delta> against
// Voigt/Reuss, Hashin-Shtrikman and (2D 50/50 checkerboard) the exact sqrt(k1 k2); naive
// averaging (eq. (15): the averaged coefficient as if homogeneous) against the ensemble
// average of the responses (eq. (16)). Windows are spread over MPI ranks (round robin).
// microstructure/type = hdf5 solves the single window in the file instead.
#include "periscale/homogenization/apparent.h"
#include "periscale/homogenization/bounds.h"
#include "periscale/randomfields/errors.h"
#include "periscale/randomfields/hdf5_io.h"
#include "periscale/randomfields/rng.h"
#include "periscale/randomfields/statistics.h"
#include "periscale/workflows/app.h"

#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <tuple>

using namespace periscale;
using namespace periscale::homogenization;
using namespace periscale::workflows;
namespace P = dealii::Patterns;
using dealii::ParameterHandler;

namespace {

void declare(ParameterHandler& prm) {
  prm.enter_subsection("microstructure");
  prm.declare_entry("type", "checkerboard",
                    P::Selection("checkerboard|polycrystal|inclusions|random_field|hdf5"),
                    "checkerboard: random two-phase grains aligned with elements; polycrystal: "
                    "Voronoi grains of a cubic crystal (tantalum constants) with random "
                    "orientations; inclusions: random non-overlapping disks/spheres of phase 1 "
                    "(diameter = grain size d); random_field: thresholded Gaussian field "
                    "(correlation length = d); hdf5: one window from hdf5_file.");
  prm.declare_entry("dim", "2", P::Integer(2, 3), "Space dimension.");
  prm.declare_entry("volume_fraction", "0.5", P::Double(0., 1.), "Volume fraction p of phase 1.");
  prm.declare_entry("contrast", "10", P::Double(1e-12, 1e12),
                    "Phase-1 / phase-0 moduli and conductivity. Bounded to [1e-12, 1e12]: the "
                    "window matrix's condition number grows with the contrast and beyond 1e12 "
                    "a double-precision solve keeps no correct digit.");
  prm.declare_entry("pixels_per_grain", "4", P::Integer(1),
                    "Elements (pixels) per grain edge d; the window of delta grains has "
                    "delta * pixels_per_grain pixels per side.");
  prm.declare_entry("phase0_conductivity", "1", P::Double(), "Conductivity of phase 0 (> 0).");
  prm.declare_entry("phase0_bulk_modulus", "1", P::Double(), "K of phase 0 [Pa] (> 0).");
  prm.declare_entry("phase0_shear_modulus", "0.6", P::Double(), "G of phase 0 [Pa] (> 0).");
  prm.declare_entry("grains_per_window", "1", P::Double(0.),
                    "polycrystal: Voronoi grains per delta^dim (grain size d).");
  prm.declare_entry("hdf5_file", "", P::Anything(), "type = hdf5: file with the phase-id array.");
  prm.declare_entry("hdf5_dataset", "/phase", P::Anything(), "type = hdf5: its dataset.");
  prm.leave_subsection();
  prm.enter_subsection("study");
  prm.declare_entry("deltas", "1, 2, 4, 8, 16, 32", P::List(P::Integer(1), 1),
                    "Window sizes delta = L/d in grains.");
  prm.declare_entry("realizations", "24", P::Integer(1), "Windows per delta.");
  prm.declare_entry("seed", "2016", P::Integer(0),
                    "Window r of size delta: seed (seed, delta, r).");
  prm.declare_entry("physics", "scalar, elasticity", P::MultipleSelection(physics_names.allowed()),
                    "scalar: conductivity / anti-plane elasticity (eq. (13)); elasticity: plane "
                    "strain in 2D.");
  prm.declare_entry("boundary_conditions", "d, t, dt",
                    P::MultipleSelection(boundary_condition_names.allowed()),
                    "d: uniform displacement (eq. (18)); t: uniform traction (eq. (19)); dt: "
                    "mixed-orthogonal (eq. (20)).");
  prm.leave_subsection();
  prm.enter_subsection("window");
  prm.declare_entry("elements_per_pixel", "1", P::Integer(1, 16), "Mesh refinement per pixel.");
  prm.declare_entry("solver", "automatic", P::Selection(linear_solver_names.allowed()),
                    "direct: UMFPACK; cg_amg: CG with Trilinos ML AMG; automatic: direct up to "
                    "direct_max_dofs.");
  prm.declare_entry("direct_max_dofs", "60000", P::Integer(1), "See solver.");
  prm.declare_entry("max_memory_gb", "0", P::Double(0.),
                    "Memory a window may take per rank [GB]; the run stops before any work when "
                    "the estimate for its largest window exceeds it. 0: 90% of the memory "
                    "available (MemAvailable) divided by the number of ranks.");
  prm.declare_entry("distributed", "false", P::Bool(),
                    "true: every window is solved by all MPI ranks together (p4est-distributed "
                    "mesh, Trilinos CG + AMG; for windows too large for one rank); false: whole "
                    "windows are spread over the ranks (round robin).");
  prm.leave_subsection();
  prm.enter_subsection("output");
  prm.declare_entry("plots", "true", P::Bool(), "PNG figures (python3-matplotlib).");
  prm.leave_subsection();
}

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

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  for (const auto& x : dealii::Utilities::split_string_list(s, ',')) out.push_back(x);
  return out;
}

} // namespace

int main(int argc, char** argv) {
  int provided = 0; // MULTIPLE: concurrent window solves call MPI inside deal.II/Trilinos
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  App app("bounds_convergence",
          "scale-dependent bounds C^d, S^t, C^dt of random microstructures (paper Sec. 3, Fig. 4)");
  int rc = 0;
  try {
    if (!app.parse(argc, argv, declare)) {
      MPI_Finalize();
      return 0;
    }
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
    for (const auto& [key, v0, v1] :
         {std::tuple{"conductivity", a.conductivity, b.conductivity},
          std::tuple{"bulk_modulus", a.bulk_modulus, b.bulk_modulus},
          std::tuple{"shear_modulus", a.shear_modulus, b.shear_modulus}})
      if (!std::isfinite(v1) || !(v1 > 0.) || !(v1 < 1e300))
        throw InvalidParameter(std::string("microstructure/phase0_") + key, format_double(v0),
                               "a value whose phase-1 counterpart (x microstructure/contrast = " +
                                   format_double(contrast) + ") stays in (0, 1e300)");
    prm.enter_subsection("study");
    std::vector<std::size_t> deltas;
    for (const auto& d : split(prm.get("deltas"))) deltas.push_back(std::stoul(d));
    const std::size_t N = std::size_t(prm.get_integer("realizations"));
    const std::uint64_t seed = std::uint64_t(prm.get_integer("seed"));
    std::vector<Physics> physics;
    for (const auto& s : split(prm.get("physics")))
      physics.push_back(physics_names.parse(s, "study/physics"));
    std::vector<BoundaryCondition> bcs;
    for (const auto& s : split(prm.get("boundary_conditions")))
      bcs.push_back(boundary_condition_names.parse(s, "study/boundary_conditions"));
    prm.leave_subsection();
    {
      std::vector<double> dd(deltas.begin(), deltas.end());
      require_distinct("study/deltas", dd);
      std::vector<std::string> ps, bs;
      for (auto ph : physics) ps.push_back(to_string(ph));
      for (auto bc : bcs) bs.push_back(to_string(bc));
      require_nonempty("study/physics", ps.size(), "scalar, elasticity");
      require_nonempty("study/boundary_conditions", bs.size(), "d, t, dt");
      require_distinct("study/physics", ps);
      require_distinct("study/boundary_conditions", bs);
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
    prm.enter_subsection("output");
    const bool plots = prm.get_bool("plots");
    prm.leave_subsection();
    std::array<std::size_t, 3> file_n{0, 0, 0};
    if (type == "hdf5") {
      if (h5file.empty()) throw InvalidParameter("microstructure/hdf5_file", "", "a file");
      deltas = {0};
      // The window's dimension is the file array's rank: every buffer below is sized from it.
      const auto probe = read_microstructure_h5(h5file, h5set, {a, b}, 1.);
      if (probe.dim != dim && app.origin("microstructure/dim") != "default")
        throw InvalidParameter("microstructure/dim", std::to_string(dim),
                               std::to_string(probe.dim) + " (the rank of " + h5file + ":" + h5set +
                                   "), or leave it unset for type = hdf5");
      dim = probe.dim;
      file_n = probe.n;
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
      const double limit = max_window_memory_gb > 0.
                               ? max_window_memory_gb * 1e9
                               : 0.9 * available_memory_bytes() / double(ranks);
      if (per_rank > limit) {
        std::ostringstream allowed, detail;
        allowed << "windows within " << limit / 1e9
                << " GB per rank (window/max_memory_gb; 0 = 90% of the available memory / ranks)";
        detail << "the largest window has " << max_dofs << " dofs and needs about "
               << per_rank / 1e9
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

    auto make = [&](std::size_t delta, std::uint64_t r) -> Microstructure {
      const std::uint64_t s = randomfields::stream_key(seed, delta, r);
      if (type == "hdf5") return read_microstructure_h5(h5file, h5set, {a, b}, 1.);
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
    // slots: per (delta, r, physics, bc): C (nv^2), S (nv^2), max |HM|, seconds
    auto slot_size = [&](Physics ph) {
      const int nv = voigt_size(ph, dim);
      return std::size_t(2 * nv * nv + 2);
    };
    std::size_t per_window = 0;
    for (auto ph : physics) per_window += slot_size(ph) * bcs.size();
    const std::size_t Nw = type == "hdf5" ? 1 : N;
    std::vector<double> data(deltas.size() * Nw * per_window, 0.), dofs(deltas.size(), 0.);
    Progress prog("windows", deltas.size() * Nw);
    std::size_t job = 0, done_here = 0;
    for (std::size_t di = 0; di < deltas.size(); ++di)
      for (std::size_t r = 0; r < Nw; ++r, ++job) {
        if (!distributed && int(job % std::size_t(ranks)) != rank) continue;
        const auto m = make(deltas[di], r);
        std::size_t off = (di * Nw + r) * per_window;
        for (auto ph : physics) {
          WindowOptions o = wo;
          o.physics = ph;
          const auto w = distributed ? solve_window_distributed(m, o, bcs, MPI_COMM_WORLD)
                                     : solve_window(m, o, bcs);
          if (ph == physics.front()) dofs[di] = double(w.dofs);
          if (distributed && rank != 0) continue; // every rank has the result; one adds it
          for (const auto& t : w.tensors) {
            std::copy(t.C.begin(), t.C.end(), data.begin() + std::ptrdiff_t(off));
            std::copy(t.S.begin(), t.S.end(), data.begin() + std::ptrdiff_t(off + t.C.size()));
            double hm = 0.;
            for (double x : t.hill_mandel) hm = std::max(hm, std::abs(x));
            data[off + 2 * t.C.size()] = hm;
            data[off + 2 * t.C.size() + 1] = t.seconds;
            off += slot_size(ph);
          }
        }
        prog.update(++done_here * std::size_t(distributed ? 1 : ranks));
      }
    prog.finish();
    MPI_Allreduce(MPI_IN_PLACE, data.data(), int(data.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, dofs.data(), int(dofs.size()), MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    if (rank != 0) {
      MPI_Finalize();
      return 0;
    }

    // statistics, tables, summary
    std::ostringstream csv, js;
    csv << "physics,bc,delta,windows,dofs,component,ensemble_mean,sd,ci95,naive_arithmetic,"
           "naive_harmonic,ensemble_minus_naive_arithmetic,max_abs_hill_mandel,"
           "seconds_per_window\n"
        << std::setprecision(10);
    std::vector<std::string> items, elastic_rows;
    std::size_t pstart = 0;
    for (auto ph : physics) {
      const int nv = voigt_size(ph, dim);
      // naive averaging (eq. (15)): solve a homogeneous window with the averaged coefficient
      // (arithmetic) and with the harmonic one; the response is that coefficient's tensor
      Phase avg = a, harm = a;
      avg.conductivity = voigt_mean(a.conductivity, b.conductivity, p);
      avg.bulk_modulus = voigt_mean(a.bulk_modulus, b.bulk_modulus, p);
      avg.shear_modulus = voigt_mean(a.shear_modulus, b.shear_modulus, p);
      harm.conductivity = reuss_mean(a.conductivity, b.conductivity, p);
      harm.bulk_modulus = reuss_mean(a.bulk_modulus, b.bulk_modulus, p);
      harm.shear_modulus = reuss_mean(a.shear_modulus, b.shear_modulus, p);
      WindowOptions o = wo;
      o.physics = ph;
      const auto na =
          solve_window(random_checkerboard(dim, 1, 2, 0., avg, avg, 1), o, {BoundaryCondition::d})
              .get(BoundaryCondition::d)
              .C;
      const auto nh =
          solve_window(random_checkerboard(dim, 1, 2, 0., harm, harm, 1), o, {BoundaryCondition::d})
              .get(BoundaryCondition::d)
              .C;
      for (std::size_t bi = 0; bi < bcs.size(); ++bi)
        for (std::size_t di = 0; di < deltas.size(); ++di) {
          // t: the hierarchy uses <S^t>^-1 (ensemble mean of compliances, then inverted)
          std::vector<std::vector<double>> samples(std::size_t(nv * nv));
          double hm = 0., secs = 0.;
          for (std::size_t r = 0; r < Nw; ++r) {
            const std::size_t off = (di * Nw + r) * per_window + pstart + bi * slot_size(ph);
            for (int e = 0; e < nv * nv; ++e)
              samples[std::size_t(e)].push_back(
                  data[off + (bcs[bi] == BoundaryCondition::t ? std::size_t(nv * nv) : 0) +
                       std::size_t(e)]);
            hm = std::max(hm, data[off + std::size_t(2 * nv * nv)]);
            secs += data[off + std::size_t(2 * nv * nv) + 1] / double(Nw);
          }
          std::vector<double> mean(std::size_t(nv * nv)), sd(mean.size()), ci(mean.size());
          for (std::size_t e = 0; e < mean.size(); ++e) {
            const auto s = randomfields::summarize(samples[e]);
            mean[e] = s.mean;
            sd[e] = Nw > 1 ? s.sd : 0.;
            ci[e] = Nw > 1 ? s.ci95 : NAN;
          }
          // report stiffness-like values: for t the inverse of the mean compliance; its CI by
          // the delta method on the diagonal (ci(S_ii) / S_ii^2)
          std::vector<double> shown = bcs[bi] == BoundaryCondition::t ? invert(mean, nv) : mean;
          for (int i = 0; i < nv; ++i) {
            const std::size_t e = std::size_t(i * nv + i);
            const double cie =
                bcs[bi] == BoundaryCondition::t ? ci[e] / (mean[e] * mean[e]) : ci[e];
            const double sde =
                bcs[bi] == BoundaryCondition::t ? sd[e] / (mean[e] * mean[e]) : sd[e];
            csv << to_string(ph) << "," << to_string(bcs[bi]) << "," << deltas[di] << "," << Nw
                << "," << dofs[di] << ",C" << i + 1 << i + 1 << "," << shown[e] << "," << sde << ","
                << cie << "," << na[e] << "," << nh[e] << "," << shown[e] - na[e] << "," << hm
                << "," << secs << "\n";
          }
          if (ph == Physics::elasticity) { // isotropic reductions, beside Hashin-Shtrikman
            const bool t = bcs[bi] == BoundaryCondition::t;
            const double K =
                t ? pressure_modulus(mean, ph, dim) : dilatational_modulus(mean, ph, dim);
            const double G = t ? shear_modulus_t(mean, dim) : shear_modulus_d(mean, dim);
            std::ostringstream row;
            row << "| " << to_string(bcs[bi]) << " | " << deltas[di] << " | " << K << " | " << G
                << " |\n";
            elastic_rows.push_back(row.str());
            csv << "elasticity," << to_string(bcs[bi]) << "," << deltas[di] << "," << Nw << ","
                << dofs[di] << "," << (t ? "K_t" : "K_d") << "," << K << ",,,,,,," << secs << "\n"
                << "elasticity," << to_string(bcs[bi]) << "," << deltas[di] << "," << Nw << ","
                << dofs[di] << "," << (t ? "G_t" : "G_d") << "," << G << ",,,,,,," << secs << "\n";
          }
          std::vector<std::string> mt, st, cs;
          for (std::size_t e = 0; e < mean.size(); ++e) {
            mt.push_back(json_number(mean[e]));
            st.push_back(json_number(sd[e]));
            cs.push_back(json_number(ci[e]));
          }
          items.push_back(json_object(
              {{"physics", json_string(to_string(ph))},
               {"bc", json_string(to_string(bcs[bi]))},
               {"delta", std::to_string(deltas[di])},
               {"windows", std::to_string(Nw)},
               {"tensor", json_string(bcs[bi] == BoundaryCondition::t ? "S^t (compliance)"
                                                                      : "C (stiffness)")},
               {"mean", json_array(mt)},
               {"sd", json_array(st)},
               {"ci95", json_array(cs)},
               {"max_abs_hill_mandel", json_number(hm)},
               {"seconds_per_window", json_number(secs)}}));
        }
      std::vector<std::string> nas, nhs;
      for (double x : na) nas.push_back(json_number(x));
      for (double x : nh) nhs.push_back(json_number(x));
      items.push_back(json_object({{"physics", json_string(to_string(ph))},
                                   {"naive_arithmetic_C", json_array(nas)},
                                   {"naive_harmonic_C", json_array(nhs)}}));
      pstart += slot_size(ph) * bcs.size();
    }
    const auto [hs_lo, hs_hi] = hashin_shtrikman(a.conductivity, b.conductivity, p, dim);
    const bool exact = type == "checkerboard" && dim == 2 && p == 0.5;
    // elastic HS bounds hold for isotropic phases (not the cubic grains of the polycrystal)
    const bool isotropic = type != "polycrystal" && type != "hdf5";
    const auto hse = hashin_shtrikman_elastic({a.bulk_modulus, b.bulk_modulus},
                                              {a.shear_modulus, b.shear_modulus}, {1. - p, p}, dim);
    randomfields::write_text_atomic(app.output("table.csv").string(), csv.str());
    randomfields::write_text_atomic(app.output("parameters.prm").string(),
                                    app.resolved_parameters());
    const std::string summary = json_object(
        {{"workflow", json_string("bounds_convergence")},
         {"git_revision", json_string(git_revision())},
         {"microstructure", json_string(type)},
         {"dim", std::to_string(dim)},
         {"volume_fraction", json_number(p)},
         {"contrast", json_number(contrast)},
         {"ranks", std::to_string(ranks)},
         {"scalar_voigt", json_number(voigt_mean(a.conductivity, b.conductivity, p))},
         {"scalar_reuss", json_number(reuss_mean(a.conductivity, b.conductivity, p))},
         {"scalar_hashin_shtrikman", json_array({json_number(hs_lo), json_number(hs_hi)})},
         {"scalar_exact", exact ? json_number(std::sqrt(a.conductivity * b.conductivity)) : "null"},
         {"elastic_hashin_shtrikman_bulk",
          isotropic ? json_array({json_number(hse.bulk_lower), json_number(hse.bulk_upper)})
                    : "null"},
         {"elastic_hashin_shtrikman_shear",
          isotropic ? json_array({json_number(hse.shear_lower), json_number(hse.shear_upper)})
                    : "null"},
         {"results", json_array(items)}});
    randomfields::write_text_atomic(app.output("summary.json").string(), summary + "\n");
    bool figs = plots && run_plot_script("plot_bounds.py", {app.output_dir().string()});
    std::ostringstream md;
    md << "# bounds_convergence: scale-dependent bounds (paper Sec. 3, eq. (21), Fig. 4)\n\n"
       << "Microstructure `" << type << "`, " << dim << "D, volume fraction " << p << ", contrast "
       << contrast << ", " << ppg << " pixels (Q1 elements x " << wo.elements_per_pixel
       << "^dim) per grain; " << Nw << " windows per delta; " << ranks << " MPI rank(s); git "
       << git_revision() << ".\n\n"
       << "Scalar references: Voigt " << voigt_mean(a.conductivity, b.conductivity, p) << ", Reuss "
       << reuss_mean(a.conductivity, b.conductivity, p) << ", Hashin-Shtrikman [" << hs_lo << ", "
       << hs_hi << "]"
       << (exact ? ", exact 2D 50/50 checkerboard sqrt(k1 k2) = " +
                       std::to_string(std::sqrt(a.conductivity * b.conductivity))
                 : std::string())
       << ". The paper's Fig. 4 shows the same hierarchy for other media; it gives no numbers to "
          "compare with.\n\n"
       << "Rows: ensemble mean of C^d and C^dt, and <S^t>^-1 for t, with 95 % CI (Student t); "
          "naive averaging = the homogeneous window with the arithmetic (Voigt) coefficient "
          "(eq. (15)); the difference column is ensemble minus naive.\n\n"
       << "| physics | BC | delta | windows | C11 | 95 % CI | naive arithmetic | ensemble − naive "
          "| "
          "max abs Hill-Mandel | s / window |\n|---|---|---|---|---|---|---|---|---|---|\n";
    {
      std::istringstream in(csv.str());
      std::string line;
      std::getline(in, line);
      while (std::getline(in, line)) {
        std::vector<std::string> c;
        std::stringstream ss(line);
        for (std::string x; std::getline(ss, x, ',');) c.push_back(x);
        if (c[5] != "C11") continue;
        md << "| " << c[0] << " | " << c[1] << " | " << c[2] << " | " << c[3] << " | " << c[6]
           << " | " << c[8] << " | " << c[9] << " | " << c[11] << " | " << c[12] << " | " << c[13]
           << " |\n";
      }
    }
    if (!elastic_rows.empty()) {
      md << "\n## Elasticity: isotropic reductions against Hashin-Shtrikman\n\n"
         << "K = response to a pure dilatation of <C> (d, dt) or 1 / (pure-pressure response of "
            "<S^t>) (t); G = mean shear diagonal (d, dt) or 1 / mean shear compliance (t). "
         << (dim == 2 ? "2D plane strain: K is the area modulus kappa = K3D + G/3. " : "");
      if (isotropic)
        md << "Hashin-Shtrikman (Walpole form): K in [" << hse.bulk_lower << ", " << hse.bulk_upper
           << "], G in [" << hse.shear_lower << ", " << hse.shear_upper
           << "]. At large delta the d and t values should close in on an effective value inside "
              "these bounds.\n\n";
      else
        md << "No Hashin-Shtrikman bounds: this microstructure's phases are not isotropic.\n\n";
      md << "| BC | delta | K | G |\n|---|---|---|---|\n";
      for (const auto& r : elastic_rows) md << r;
    }
    md << "\n"
       << (figs ? "![Hierarchy of bounds against delta](hierarchy.png)\n\n" : "(no figures)\n\n")
       << "Files: `table.csv` (every diagonal component), `summary.json` (full mean tensors, SD, "
          "CI), `parameters.prm`.\n";
    randomfields::write_text_atomic(app.output("report.md").string(), md.str());
    std::cerr << "[bounds_convergence] wrote " << app.output("report.md").string() << std::endl;
  } catch (const std::exception& e) {
    if (rank == 0) std::cerr << app.name() << ": error: " << app.explain(e) << std::endl;
    rc = 1;
  }
  MPI_Finalize();
  return rc;
}

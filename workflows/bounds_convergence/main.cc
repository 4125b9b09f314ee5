// Workflow bounds_convergence (paper Sec. 3, eqs. (15)-(21), Fig. 4 analog): ensembles of
// mesoscale windows of size delta = L/d cut from random microstructures, solved under the d, t
// and dt boundary conditions; the hierarchy <S^t_delta>^-1 <= ... <= <C^d_delta> against
// Voigt/Reuss, Hashin-Shtrikman and (2D 50/50 checkerboard) the exact sqrt(k1 k2); naive
// averaging (eq. (15): the averaged coefficient as if homogeneous) against the ensemble
// average of the responses (eq. (16)). Windows are spread over MPI ranks (round robin).
// microstructure/type = hdf5 solves the single window in the file instead, with N phases from
// a phase table and the classical bounds from the file's own volume fractions.
// Sampling: a fixed number of windows per delta, or sequential (study/target_ci_fraction): more
// windows in fixed batches until the 95 % CI of every diagonal component is below a fraction of
// the d-t bound gap at that delta; antithetic (phase-swapped) pairs for the 50/50 two-phase
// checkerboard. Batches do not depend on the number of ranks, so neither do the results.
// Every window's tensors go to windows.h5 (the scatter behind each mean).
#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/homogenization/apparent.h"
#include "periscale/homogenization/bounds.h"
#include "periscale/randomfields/rng.h"
#include "periscale/randomfields/statistics.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/mpi_session.h"
#include "periscale/workflows/spread.h"
#include "periscale/workflows/window_study.h"

#include "bounds_setup.h"

#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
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
  prm.declare_entry("phase0_conductivity", "1", P::Double(0.), "Conductivity of phase 0 (> 0).");
  prm.declare_entry("phase0_bulk_modulus", "1", P::Double(0.), "K of phase 0 [Pa] (> 0).");
  prm.declare_entry("phase0_shear_modulus", "0.6", P::Double(0.), "G of phase 0 [Pa] (> 0).");
  prm.declare_entry("grains_per_window", "1", P::Double(0.),
                    "polycrystal: Voronoi grains per delta^dim (grain size d).");
  prm.declare_entry("hdf5_file", "", P::Anything(), "type = hdf5: file with the phase-id array.");
  prm.declare_entry("hdf5_dataset", "/phase", P::Anything(), "type = hdf5: its dataset.");
  prm.declare_entry(
      "phase_table", "", P::Anything(),
      "type = hdf5: CSV file with one row per phase id, in order from 0, header "
      "'phase,name,bulk_modulus_Pa,shear_modulus_Pa,conductivity,density_kg_m3' ('#' lines are "
      "comments). Empty: the file holds two phases, 0 (phase0_*) and 1 (phase 0 x contrast). "
      "Naive, Voigt, Reuss and Hashin-Shtrikman values then come from the file's own volume "
      "fractions.");
  prm.leave_subsection();
  prm.enter_subsection("study");
  prm.declare_entry("target_ci_fraction", "0", P::Double(0., 1.),
                    "Sequential sampling: 0 = exactly `realizations` windows per delta. > 0: after "
                    "the first `realizations`, add `batch` windows at a time until, for every "
                    "physics, BC and diagonal component, the 95 % CI half-width of the ensemble "
                    "value is at most this fraction of the bound gap <C^d> - <S^t>^-1 at that "
                    "delta (Voigt - Reuss of the naive tensors when d or t is not computed), or "
                    "max_realizations is reached.");
  prm.declare_entry("max_realizations", "400", P::Integer(1),
                    "Sequential sampling: at most this many windows per delta.");
  prm.declare_entry("batch", "8", P::Integer(1),
                    "Sequential sampling: windows added per delta and step (independent of the "
                    "number of MPI ranks, so the decision and the result are too).");
  prm.declare_entry("antithetic", "auto", P::Selection("auto|true|false"),
                    "Antithetic pairs: window 2i+1 is window 2i with phases 0 and 1 swapped; the "
                    "statistics (CI) are over the pair means. Valid only where the swap leaves "
                    "the distribution unchanged: the two-phase checkerboard with volume_fraction "
                    "0.5. auto: on exactly there.");
  prm.declare_entry("physics", "scalar, elasticity", P::MultipleSelection(physics_names.allowed()),
                    "scalar: conductivity / anti-plane elasticity (eq. (13)); elasticity: plane "
                    "strain in 2D.");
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
}

// Ensemble estimate of one tensor entry over a delta's windows. Antithetic: the independent
// units are the pair means (windows 2i, 2i+1), so the CI is over N/2 units.
struct Estimate {
  double mean = 0., sd = 0., ci95 = NAN; // sd: of the windows; ci95: of the mean (Student t)
  std::size_t units = 0;
};
Estimate estimate(const std::vector<double>& x, bool antithetic) {
  Estimate e;
  const auto w = randomfields::summarize(x);
  e.mean = w.mean;
  e.sd = x.size() > 1 ? w.sd : 0.;
  std::vector<double> units;
  if (antithetic)
    for (std::size_t i = 0; i + 1 < x.size(); i += 2) units.push_back(0.5 * (x[i] + x[i + 1]));
  else
    units = x;
  e.units = units.size();
  if (units.size() > 1) e.ci95 = randomfields::summarize(units).ci95;
  return e;
}

// Statistics of one (delta, physics, bc): per entry of C (d, dt) or S (t) over the windows;
// `shown` is stiffness-like (t: the inverse of the mean compliance, CI of its diagonal by
// the delta method ci(S_ii) / S_ii^2).
struct Stats {
  std::vector<Estimate> entry;            // nv^2
  std::vector<double> mean, shown;        // nv^2
  std::vector<double> shown_sd, shown_ci; // diagonal, nv
  double hm = 0., seconds = 0., asymmetry = 0.;
  std::size_t units = 0;
};

// What the windows gave, for the outputs: per delta the windows' values (per_window each, in
// realization order: volume fractions, then per (physics, bc) C, S, max |HM|, seconds,
// asymmetry), the largest dofs, the naive tensors per physics, and the statistics.
struct Ensemble {
  std::size_t nphases = 0, per_window = 0;
  const std::vector<std::vector<double>>& store;
  const std::vector<double>& dofs;
  const std::vector<std::vector<double>>&naive_a, &naive_h;
  const homogenization::Phase &avg, &harm; // the naive phases (arithmetic, harmonic)
  std::size_t windows_first = 0;           // windows per delta of the first round
  const std::vector<bool>& reached;        // per delta: the sampling target was met
  std::function<std::size_t(std::size_t pi, std::size_t bi)> slot_offset;
  std::function<Stats(std::size_t di, std::size_t pi, std::size_t bi)> stats;
};

// table.csv, summary.json, windows.h5, the figures and report.md (rank 0)
bool write_outputs(App& app, const bounds::BoundsSetup& su, const Ensemble& ens, int ranks) {
  // (the set-up's names, as the paper's equations use them)
  const auto& [type, dim, p, a, b, deltas, N, N_max, batch, target_ci] = std::tie(
      su.type, su.dim, su.p, su.a, su.b, su.deltas, su.N, su.N_max, su.batch, su.target_ci);
  const auto& [physics, bcs, wo, distributed, plots, phases, fractions, antithetic] = std::tie(
      su.physics, su.bcs, su.wo, su.distributed, su.plots, su.phases, su.fractions, su.antithetic);
  const auto& [contrast, ppg] = std::tie(su.contrast, su.ppg);
  const std::size_t nphases = ens.nphases, per_window = ens.per_window;
  const auto& [store, dofs, naive_a, naive_h] =
      std::tie(ens.store, ens.dofs, ens.naive_a, ens.naive_h);
  const auto& [avg, harm, reached] = std::tie(ens.avg, ens.harm, ens.reached);
  const std::size_t Nw = ens.windows_first;
  const auto& stats = ens.stats;
  const auto& slot_offset = ens.slot_offset;
  auto count = [&](std::size_t di) { return store[di].size() / per_window; };

  // statistics, tables, summary
  std::ostringstream csv, js;
  csv << "physics,bc,delta,windows,dofs,component,ensemble_mean,sd,ci95,naive_arithmetic,"
         "naive_harmonic,ensemble_minus_naive_arithmetic,max_abs_hill_mandel,"
         "seconds_per_window,independent_samples,mean_phase1_fraction,max_asymmetry\n"
      << std::setprecision(10);
  std::vector<std::string> items, elastic_rows;
  auto phase1_fraction = [&](std::size_t di) {
    if (nphases < 2) return double(NAN);
    double f = 0.;
    for (std::size_t r = 0; r < count(di); ++r) f += store[di][r * per_window + 1];
    return f / double(count(di));
  };
  for (std::size_t pi = 0; pi < physics.size(); ++pi) {
    const Physics ph = physics[pi];
    const int nv = voigt_size(ph, dim);
    const auto& na = naive_a[pi];
    const auto& nh = naive_h[pi];
    for (std::size_t bi = 0; bi < bcs.size(); ++bi)
      for (std::size_t di = 0; di < deltas.size(); ++di) {
        const auto st = stats(di, pi, bi);
        const std::size_t n = count(di);
        std::ostringstream tail_s;
        tail_s << "," << st.units << "," << format_double(phase1_fraction(di)) << ","
               << format_double(st.asymmetry) << "\n";
        const std::string tail = tail_s.str();
        for (int i = 0; i < nv; ++i) {
          const std::size_t e = std::size_t(i * nv + i);
          csv << to_string(ph) << "," << to_string(bcs[bi]) << "," << deltas[di] << "," << n << ","
              << dofs[di] << ",C" << i + 1 << i + 1 << "," << st.shown[e] << ","
              << st.shown_sd[std::size_t(i)] << "," << st.shown_ci[std::size_t(i)] << "," << na[e]
              << "," << nh[e] << "," << st.shown[e] - na[e] << "," << st.hm << "," << st.seconds
              << tail;
        }
        if (ph == Physics::elasticity) { // isotropic reductions, beside Hashin-Shtrikman
          const bool t = bcs[bi] == BoundaryCondition::t;
          const double K =
              t ? pressure_modulus(st.mean, ph, dim) : dilatational_modulus(st.mean, ph, dim);
          const double G = t ? shear_modulus_t(st.mean, dim) : shear_modulus_d(st.mean, dim);
          std::ostringstream row;
          row << "| " << to_string(bcs[bi]) << " | " << deltas[di] << " | " << K << " | " << G
              << " |\n";
          elastic_rows.push_back(row.str());
          csv << "elasticity," << to_string(bcs[bi]) << "," << deltas[di] << "," << n << ","
              << dofs[di] << "," << (t ? "K_t" : "K_d") << "," << K << ",,,,,,," << st.seconds
              << tail << "elasticity," << to_string(bcs[bi]) << "," << deltas[di] << "," << n << ","
              << dofs[di] << "," << (t ? "G_t" : "G_d") << "," << G << ",,,,,,," << st.seconds
              << tail;
        }
        std::vector<std::string> mt, sdv, cs;
        for (const auto& e : st.entry) {
          mt.push_back(json_number(e.mean));
          sdv.push_back(json_number(e.sd));
          cs.push_back(json_number(e.ci95));
        }
        items.push_back(json_object(
            {{"physics", json_string(to_string(ph))},
             {"bc", json_string(to_string(bcs[bi]))},
             {"delta", std::to_string(deltas[di])},
             {"windows", std::to_string(n)},
             {"independent_samples", std::to_string(st.units)},
             {"tensor",
              json_string(bcs[bi] == BoundaryCondition::t ? "S^t (compliance)" : "C (stiffness)")},
             {"mean", json_array(mt)},
             {"sd", json_array(sdv)},
             {"ci95", json_array(cs)},
             {"max_abs_hill_mandel", json_number(st.hm)},
             {"max_asymmetry", json_number(st.asymmetry)},
             {"seconds_per_window", json_number(st.seconds)}}));
      }
    std::vector<std::string> nas, nhs;
    for (double x : na) nas.push_back(json_number(x));
    for (double x : nh) nhs.push_back(json_number(x));
    items.push_back(json_object({{"physics", json_string(to_string(ph))},
                                 {"naive_arithmetic_C", json_array(nas)},
                                 {"naive_harmonic_C", json_array(nhs)}}));
  }

  // every window's tensors (the scatter behind the means)
  {
    auto f = h5::File::create(app.output("windows.h5").string());
    std::size_t total = 0;
    for (std::size_t di = 0; di < deltas.size(); ++di) total += count(di);
    std::vector<double> vf;
    std::vector<std::size_t> windows;
    for (std::size_t di = 0; di < deltas.size(); ++di) {
      windows.push_back(count(di));
      for (std::size_t r = 0; r < count(di); ++r)
        for (std::size_t q = 0; q < nphases; ++q) vf.push_back(store[di][r * per_window + q]);
    }
    write_window_rows(f, deltas, windows, " (antithetic pairs: 2k and 2k+1)");
    f.write("/volume_fractions", {total, nphases}, vf.data(),
            {"1", "volume fraction of each phase in each window (windows, phases)"});
    for (std::size_t pi = 0; pi < physics.size(); ++pi)
      for (std::size_t bi = 0; bi < bcs.size(); ++bi) {
        const std::uint64_t nv = std::uint64_t(voigt_size(physics[pi], dim));
        const std::string g = "/" + to_string(physics[pi]) + "/" + to_string(bcs[bi]) + "/";
        std::vector<double> C, S, hm, secs, asym;
        for (std::size_t di = 0; di < deltas.size(); ++di)
          for (std::size_t r = 0; r < count(di); ++r) {
            const double* w = store[di].data() + r * per_window + slot_offset(pi, bi);
            C.insert(C.end(), w, w + nv * nv);
            S.insert(S.end(), w + nv * nv, w + 2 * nv * nv);
            hm.push_back(w[2 * nv * nv]);
            secs.push_back(w[2 * nv * nv + 1]);
            asym.push_back(w[2 * nv * nv + 2]);
          }
        const bool elastic = physics[pi] == Physics::elasticity;
        const std::string under = " of each window under " + to_string(bcs[bi]) +
                                  " boundary conditions (windows, nv, nv), Voigt order, "
                                  "engineering shear";
        f.write(g + "C", {total, nv, nv}, C.data(),
                {elastic ? "Pa" : "1", (elastic ? "apparent stiffness tensor"
                                                : "apparent conductivity tensor (in "
                                                  "units of phase0_conductivity)") +
                                           under});
        f.write(g + "S", {total, nv, nv}, S.data(),
                {elastic ? "1/Pa" : "1",
                 (elastic ? "apparent compliance tensor (inverse of C)"
                          : "apparent resistivity tensor (inverse of C, in units of "
                            "1/phase0_conductivity)") +
                     under});
        f.write(g + "max_abs_hill_mandel", hm,
                {elastic ? "Pa" : "1",
                 "max over load cases of |<sigma . eps> - <sigma> . <eps>| of each window "
                 "(the Hill-Mandel condition; 0 exactly)"});
        f.write(g + "seconds", secs, {"s", "wall time of each window's solves"});
        f.write(g + "asymmetry", asym,
                {"1", "max |M_ij - M_ji| / max |M_ii| of each window's response matrix"});
      }
    f.attribute("/", "description",
                "Per-window apparent tensors (Voigt, engineering shear) of bounds_convergence: "
                "/<physics>/<bc>/C and S have shape (windows, nv, nv); row i belongs to "
                "/delta[i], /realization[i], /volume_fractions[i, :]. Antithetic pairs: "
                "realizations 2k and 2k+1.");
    f.attribute("/", "antithetic", std::int64_t(antithetic ? 1 : 0));
    f.attribute("/", "parameters", app.resolved_parameters());
    f.commit();
  }

  const auto [hs_lo, hs_hi] = hashin_shtrikman(
      [&] {
        std::vector<double> k;
        for (const auto& q : phases) k.push_back(q.conductivity);
        return k;
      }(),
      fractions, dim);
  const double scalar_voigt = avg.conductivity, scalar_reuss = harm.conductivity;
  const bool exact = type == "checkerboard" && dim == 2 && p == 0.5;
  // elastic HS bounds hold for isotropic phases (not the cubic grains of the polycrystal)
  const bool isotropic = type != "polycrystal";
  std::vector<double> Ks, Gs;
  for (const auto& q : phases) {
    Ks.push_back(q.bulk_modulus);
    Gs.push_back(q.shear_modulus);
  }
  const auto hse = hashin_shtrikman_elastic(Ks, Gs, fractions, dim);
  h5::write_text_atomic(app.output("table.csv").string(), csv.str());
  std::vector<std::string> fr, per_delta;
  for (double x : fractions) fr.push_back(json_number(x));
  for (std::size_t di = 0; di < deltas.size(); ++di)
    per_delta.push_back(
        json_object({{"delta", std::to_string(deltas[di])},
                     {"windows", std::to_string(count(di))},
                     {"target_reached", reached[di] && target_ci > 0. ? "true" : "false"},
                     {"mean_phase1_fraction", json_number(phase1_fraction(di))}}));
  std::vector<std::string> phase_items;
  for (const auto& q : phases)
    phase_items.push_back(json_object({{"name", json_string(q.name)},
                                       {"bulk_modulus_Pa", json_number(q.bulk_modulus)},
                                       {"shear_modulus_Pa", json_number(q.shear_modulus)},
                                       {"conductivity", json_number(q.conductivity)},
                                       {"density_kg_m3", json_number(q.density)}}));
  const std::string summary = json_object(
      {{"workflow", json_string("bounds_convergence")},
       {"git_revision", json_string(git_revision())},
       {"microstructure", json_string(type)},
       {"dim", std::to_string(dim)},
       {"volume_fraction", json_number(type == "hdf5" ? fractions.back() : p)},
       {"volume_fractions", json_array(fr)},
       {"volume_fractions_from", json_string(type == "hdf5" ? "file" : "parameter")},
       {"phases", json_array(phase_items)},
       {"contrast", json_number(contrast)},
       {"ranks", std::to_string(ranks)},
       {"sampling", json_object({{"target_ci_fraction", json_number(target_ci)},
                                 {"first_batch", std::to_string(Nw)},
                                 {"batch", std::to_string(batch)},
                                 {"max_realizations", std::to_string(N_max)},
                                 {"antithetic", antithetic ? "true" : "false"},
                                 {"per_delta", json_array(per_delta)}})},
       {"scalar_voigt", json_number(scalar_voigt)},
       {"scalar_reuss", json_number(scalar_reuss)},
       {"scalar_hashin_shtrikman", json_array({json_number(hs_lo), json_number(hs_hi)})},
       {"scalar_exact", exact ? json_number(std::sqrt(a.conductivity * b.conductivity)) : "null"},
       {"elastic_hashin_shtrikman_bulk",
        isotropic ? json_array({json_number(hse.bulk_lower), json_number(hse.bulk_upper)})
                  : "null"},
       {"elastic_hashin_shtrikman_shear",
        isotropic ? json_array({json_number(hse.shear_lower), json_number(hse.shear_upper)})
                  : "null"},
       {"results", json_array(items)}});
  h5::write_text_atomic(app.output("summary.json").string(), summary + "\n");
  bool figs = plots && run_plot_script("plot_bounds.py", {app.output_dir().string()});
  std::ostringstream md;
  md << "# bounds_convergence: scale-dependent bounds (paper Sec. 3, eq. (21), Fig. 4)\n\n"
     << "Microstructure `" << type << "`, " << dim << "D, ";
  if (type == "hdf5") {
    md << phases.size() << " phases, volume fractions from the file (";
    for (std::size_t q = 0; q < phases.size(); ++q)
      md << (q ? ", " : "") << phases[q].name << " " << fractions[q];
    md << ")";
  } else
    md << "volume fraction " << p << ", contrast " << contrast;
  md << ", " << ppg << " pixels (Q1 elements x " << wo.elements_per_pixel << "^dim) per grain; "
     << ranks << " MPI rank(s); git " << git_revision() << ".\n\n"
     << "Scalar references: Voigt " << scalar_voigt << ", Reuss " << scalar_reuss
     << ", Hashin-Shtrikman [" << hs_lo << ", " << hs_hi << "]"
     << (exact ? ", exact 2D 50/50 checkerboard sqrt(k1 k2) = " +
                     std::to_string(std::sqrt(a.conductivity * b.conductivity))
               : std::string())
     << ". The paper's Fig. 4 shows the same hierarchy for other media; it gives no numbers to "
        "compare with.\n\n";
  md << "## Sampling\n\n"
     << (target_ci > 0.
             ? "Sequential: " + std::to_string(Nw) + " windows per delta, then " +
                   std::to_string(batch) +
                   " more at a time until every diagonal component's 95 % CI half-width is at "
                   "most " +
                   format_double(target_ci) +
                   " x the bound gap <C^d> - <S^t>^-1 at that delta, or " + std::to_string(N_max) +
                   " windows."
             : "Fixed: " + std::to_string(Nw) + " windows per delta.")
     << (antithetic ? " Antithetic pairs (window 2k+1 = window 2k with the phases swapped); "
                      "CIs over the pair means."
                    : "")
     << "\n\n| delta | windows | independent units | mean phase-1 fraction | target reached "
        "|\n|---|---|---|---|---|\n";
  for (std::size_t di = 0; di < deltas.size(); ++di)
    md << "| " << deltas[di] << " | " << count(di) << " | "
       << (antithetic ? count(di) / 2 : count(di)) << " | " << phase1_fraction(di) << " | "
       << (target_ci > 0. ? (reached[di] ? "yes" : "no (max_realizations)") : "-") << " |\n";
  md << "\nRows: ensemble mean of C^d and C^dt, and <S^t>^-1 for t, with 95 % CI (Student t); "
        "naive averaging = the homogeneous window with the arithmetic (Voigt) coefficient "
        "(eq. (15)); the difference column is ensemble minus naive. C^dt is the symmetric "
        "tensor whose diagonal is each unit load case's energy; its largest dropped skew part "
        "is the last column.\n\n"
     << "| physics | BC | delta | windows | C11 | 95 % CI | naive arithmetic | ensemble − naive "
        "| max abs Hill-Mandel | s / window | max skew of M |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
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
         << " | " << c[16] << " |\n";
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
        "CI, sampling), `windows.h5` (every window's C and S, delta, realization, volume "
        "fractions), `parameters.prm`.\n";
  h5::write_text_atomic(app.output("report.md").string(), md.str());
  std::cerr << "[bounds_convergence] wrote " << app.output("report.md").string() << std::endl;
  return true;
}

bool run(App& app, const WindowEnsemble& ensemble, const MpiSession& mpi) {
  const int rank = mpi.rank(), ranks = mpi.ranks();
  const bounds::BoundsSetup su = bounds::read_setup(app, ensemble, ranks);
  // (the set-up's names, as the paper's equations use them)
  const auto& [type, dim, p, a, b, deltas, N, N_max, batch, target_ci] = std::tie(
      su.type, su.dim, su.p, su.a, su.b, su.deltas, su.N, su.N_max, su.batch, su.target_ci);
  const auto& [physics, bcs, wo, distributed, plots, phases, fractions, antithetic] = std::tie(
      su.physics, su.bcs, su.wo, su.distributed, su.plots, su.phases, su.fractions, su.antithetic);
  auto make = [&](std::size_t delta, std::uint64_t r) { return bounds::window(su, delta, r); };
  // per window: volume fractions (one per phase), then per (physics, bc): C (nv^2), S (nv^2),
  // max |HM|, seconds, asymmetry
  const std::size_t nphases = type == "polycrystal" ? 1 : phases.size();
  auto slot_size = [&](Physics ph) {
    const int nv = voigt_size(ph, dim);
    return std::size_t(2 * nv * nv + 3);
  };
  std::size_t per_window = nphases;
  for (auto ph : physics) per_window += slot_size(ph) * bcs.size();
  auto slot_offset = [&](std::size_t pi, std::size_t bi) {
    std::size_t off = nphases;
    for (std::size_t q = 0; q < pi; ++q) off += slot_size(physics[q]) * bcs.size();
    return off + bi * slot_size(physics[pi]);
  };
  // store[di]: the windows of delta di so far, per_window values each, in realization order
  std::vector<std::vector<double>> store(deltas.size());
  std::vector<double> dofs(deltas.size(), 0.);
  auto count = [&](std::size_t di) { return store[di].size() / per_window; };
  // One step: windows [count, count + add[di]) of every delta, round robin over the ranks.
  std::size_t round_no = 0;
  auto run_round = [&](const std::vector<std::size_t>& add) {
    std::vector<std::pair<std::size_t, std::size_t>> jobs; // (delta index, realization)
    for (std::size_t di = 0; di < deltas.size(); ++di)
      for (std::size_t k = 0; k < add[di]; ++k) jobs.push_back({di, count(di) + k});
    // one window after another on a rank (its solve uses the rank's threads), or each window
    // by all ranks together (distributed)
    const auto buf = run_spread(
        jobs.size(), per_window, round_no++ == 0 ? "windows" : "more windows",
        [&](std::size_t j, double* out) {
          const auto [di, r] = jobs[j];
          const auto m = make(deltas[di], r);
          for (std::size_t q = 0; q < nphases; ++q)
            out[q] = type == "polycrystal" ? 1. : m.volume_fraction(int(q));
          for (std::size_t pi = 0; pi < physics.size(); ++pi) {
            WindowOptions o = wo;
            o.physics = physics[pi];
            const auto w = distributed ? solve_window_distributed(m, o, bcs, MPI_COMM_WORLD)
                                       : solve_window(m, o, bcs);
            if (pi == 0) dofs[di] = double(w.dofs);
            for (std::size_t bi = 0; bi < bcs.size(); ++bi) {
              const auto& t = w.tensors[bi];
              double* o2 = out + slot_offset(pi, bi);
              std::copy(t.C.begin(), t.C.end(), o2);
              std::copy(t.S.begin(), t.S.end(), o2 + t.C.size());
              double hm = 0.;
              for (double x : t.hill_mandel) hm = std::max(hm, std::abs(x));
              o2[2 * t.C.size()] = hm;
              o2[2 * t.C.size() + 1] = t.seconds;
              o2[2 * t.C.size() + 2] = t.asymmetry;
            }
          }
        },
        distributed ? SpreadMode::all_ranks : SpreadMode::serial);
    MPI_Allreduce(MPI_IN_PLACE, dofs.data(), int(dofs.size()), MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    for (std::size_t j = 0; j < jobs.size(); ++j)
      store[jobs[j].first].insert(store[jobs[j].first].end(),
                                  buf.begin() + std::ptrdiff_t(j * per_window),
                                  buf.begin() + std::ptrdiff_t((j + 1) * per_window));
  };

  // naive averaging (eq. (15)): a homogeneous window with the volume-averaged coefficient
  // (arithmetic) and with the harmonic one, over the reference volume fractions
  auto mean_phase = [&](bool harmonic) {
    Phase m = a;
    m.conductivity = m.bulk_modulus = m.shear_modulus = 0.;
    for (std::size_t q = 0; q < phases.size(); ++q) {
      const double c = fractions[q];
      m.conductivity += harmonic ? c / phases[q].conductivity : c * phases[q].conductivity;
      m.bulk_modulus += harmonic ? c / phases[q].bulk_modulus : c * phases[q].bulk_modulus;
      m.shear_modulus += harmonic ? c / phases[q].shear_modulus : c * phases[q].shear_modulus;
    }
    if (harmonic) {
      m.conductivity = 1. / m.conductivity;
      m.bulk_modulus = 1. / m.bulk_modulus;
      m.shear_modulus = 1. / m.shear_modulus;
    }
    return m;
  };
  const Phase avg = mean_phase(false), harm = mean_phase(true);
  std::vector<std::vector<double>> naive_a, naive_h; // per physics
  for (auto ph : physics) {
    WindowOptions o = wo;
    o.physics = ph;
    naive_a.push_back(
        solve_window(random_checkerboard(dim, 1, 2, 0., avg, avg, 1), o, {BoundaryCondition::d})
            .get(BoundaryCondition::d)
            .C);
    naive_h.push_back(
        solve_window(random_checkerboard(dim, 1, 2, 0., harm, harm, 1), o, {BoundaryCondition::d})
            .get(BoundaryCondition::d)
            .C);
  }

  auto stats = [&](std::size_t di, std::size_t pi, std::size_t bi) {
    const int nv = voigt_size(physics[pi], dim);
    const bool t = bcs[bi] == BoundaryCondition::t;
    const std::size_t n = count(di), off = slot_offset(pi, bi);
    Stats st;
    st.mean.resize(std::size_t(nv * nv));
    std::vector<double> x(n);
    for (int e = 0; e < nv * nv; ++e) {
      for (std::size_t r = 0; r < n; ++r)
        x[r] = store[di][r * per_window + off + (t ? std::size_t(nv * nv) : 0) + std::size_t(e)];
      st.entry.push_back(estimate(x, antithetic));
      st.mean[std::size_t(e)] = st.entry.back().mean;
    }
    st.units = st.entry.front().units;
    for (std::size_t r = 0; r < n; ++r) {
      const double* w = store[di].data() + r * per_window + off + std::size_t(2 * nv * nv);
      st.hm = std::max(st.hm, w[0]);
      st.seconds += w[1] / double(n);
      st.asymmetry = std::max(st.asymmetry, w[2]);
    }
    st.shown = t ? invert(st.mean, nv) : st.mean;
    for (int i = 0; i < nv; ++i) {
      const auto& e = st.entry[std::size_t(i * nv + i)];
      const double scale = t ? 1. / (e.mean * e.mean) : 1.;
      st.shown_sd.push_back(e.sd * scale);
      st.shown_ci.push_back(e.ci95 * scale);
    }
    return st;
  };
  // bound gap per diagonal component at delta di: <C^d> - <S^t>^-1, or Voigt - Reuss
  const auto bc_index = [&](BoundaryCondition bc) -> std::ptrdiff_t {
    const auto it = std::find(bcs.begin(), bcs.end(), bc);
    return it == bcs.end() ? -1 : it - bcs.begin();
  };
  auto converged = [&](std::size_t di) {
    for (std::size_t pi = 0; pi < physics.size(); ++pi) {
      const int nv = voigt_size(physics[pi], dim);
      std::vector<Stats> st; // each BC's statistics once
      for (std::size_t bi = 0; bi < bcs.size(); ++bi) st.push_back(stats(di, pi, bi));
      std::vector<double> gap(static_cast<std::size_t>(nv), 0.);
      const auto id = bc_index(BoundaryCondition::d), it = bc_index(BoundaryCondition::t);
      for (int i = 0; i < nv; ++i) {
        const std::size_t e = std::size_t(i * nv + i);
        gap[std::size_t(i)] = id >= 0 && it >= 0
                                  ? st[std::size_t(id)].shown[e] - st[std::size_t(it)].shown[e]
                                  : std::abs(naive_a[pi][e] - naive_h[pi][e]);
      }
      for (const auto& s : st)
        for (int i = 0; i < nv; ++i)
          if (!(s.shown_ci[std::size_t(i)] <= target_ci * gap[std::size_t(i)])) return false;
    }
    return true;
  };

  const std::size_t Nw = type == "hdf5" ? 1 : N;
  run_round(std::vector<std::size_t>(deltas.size(), Nw));
  std::vector<bool> reached(deltas.size(), target_ci == 0. || type == "hdf5");
  for (;;) { // sequential sampling: every rank takes the same decision from the same data
    std::vector<std::size_t> add(deltas.size(), 0);
    bool any = false;
    for (std::size_t di = 0; di < deltas.size(); ++di) {
      if (reached[di]) continue;
      if (converged(di)) {
        reached[di] = true;
        continue;
      }
      add[di] = std::min(batch, N_max - count(di));
      any = any || add[di] > 0;
    }
    if (!any) break;
    run_round(add);
  }
  if (rank != 0) return false;

  return write_outputs(
      app, su,
      {nphases, per_window, store, dofs, naive_a, naive_h, avg, harm, Nw, reached, slot_offset,
       [&](std::size_t di, std::size_t pi, std::size_t bi) { return stats(di, pi, bi); }},
      ranks);
}

} // namespace

int main(int argc, char** argv) {
  WindowStudyDefinition def;
  def.name = "bounds_convergence";
  def.description =
      "scale-dependent bounds C^d, S^t, C^dt of random microstructures (paper Sec. 3, Fig. 4)";
  // window solves on OpenMP threads call deal.II/Trilinos, which call MPI inside them
  def.threads = MpiSession::Threads::multiple;
  def.ensemble.deltas = "1, 2, 4, 8, 16, 32";
  def.ensemble.deltas_doc = "Window sizes delta = L/d in grains.";
  def.ensemble.realizations = "24";
  def.ensemble.realizations_doc =
      "Windows per delta (with target_ci_fraction > 0: the first batch). Rounded up to an even "
      "number when antithetic pairs are used.";
  def.ensemble.seed_doc = "Window r of size delta: seed (seed, delta, r).";
  def.ensemble.boundary_conditions = "d, t, dt";
  def.ensemble.boundary_conditions_allowed = boundary_condition_names.allowed();
  def.ensemble.boundary_conditions_doc = "d: uniform displacement (eq. (18)); t: uniform traction "
                                         "(eq. (19)); dt: mixed-orthogonal (eq. (20)).";
  def.declare = declare;
  def.run = run;
  return run_window_study(argc, argv, def);
}

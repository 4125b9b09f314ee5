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

#include "bounds_outputs.h"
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
using bounds::Ensemble;
using bounds::estimate;
using bounds::Stats;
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

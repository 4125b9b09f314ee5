// Workflow finite_strain_bounds (paper Fig. 4c): ensembles of windows of delta grains of a random
// composite of hyperelastic phases (neo-Hookean or Ogden; stiff inclusions in a matrix, or a
// checkerboard; 2D plane strain or 3D),
// stretched to max_stretch in uniaxial stress under the d, dt and t conditions (formulation,
// orderings: homogenization/include/periscale/homogenization/finite_strain.h). Reports the mean
// stress-stretch and energy-stretch responses with 95 % CIs per delta, the hierarchy against
// delta at the final stretch, the affine (Voigt-type) energy bound and the naive response (the
// homogeneous phase of averaged moduli). Windows go round robin over MPI ranks and over OpenMP
// threads; each result lands in a fixed slot, so ranks and threads do not change the numbers.
#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/homogenization/finite_strain.h"
#include "periscale/randomfields/rng.h"
#include "periscale/randomfields/statistics.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/mpi_session.h"
#include "periscale/workflows/spread.h"
#include "periscale/workflows/window_study.h"

#include <mpi.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <exception>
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
  prm.declare_entry("type", "inclusions", P::Selection("inclusions|checkerboard|hdf5"),
                    "inclusions: random non-overlapping disks of diameter grain_pixels (phase 1) "
                    "in the matrix (phase 0) up to inclusion_fraction; checkerboard: square "
                    "grains of grain_pixels, each phase 1 with probability inclusion_fraction; "
                    "hdf5: one window from hdf5_file (ids 0 matrix, 1 inclusion; 2D or 3D "
                    "from the dataset's rank).");
  prm.declare_entry("dim", "2", P::Integer(2, 3),
                    "2: plane strain on pixels; 3: voxels (hexahedra), spheres of diameter "
                    "grain_pixels or cubic grains.");
  prm.declare_entry("inclusion_fraction", "0.3", P::Double(0., 1.),
                    "Volume fraction of phase 1 (inclusions: at most 0.6).");
  prm.declare_entry("grain_pixels", "6", P::Integer(2),
                    "Grain size d in pixels; a window of delta has delta * grain_pixels pixels "
                    "per edge (one Q1 element per pixel).");
  for (const char* ph : {"matrix", "inclusion"}) {
    const std::string n(ph);
    prm.declare_entry(n + "_model", "neo_hookean",
                      P::Selection("neo_hookean|ogden_coupled|ogden_isochoric"),
                      "Law of the " + n +
                          " (homogenization/src/hyperelastic.h): neo_hookean (G, K); "
                          "ogden_coupled: sum_p mu_p/alpha_p (sum_a lambda_a^alpha_p - 3) - "
                          "sum_p mu_p ln J + L/2 ln^2 J; ogden_isochoric: the same terms on the "
                          "J^(-1/3)-scaled stretches + K/2 ln^2 J. Ogden: G = sum_p mu_p "
                          "alpha_p / 2 (" +
                          n + "_shear_modulus is not used).");
    prm.declare_entry(n + "_ogden_mu", "", P::List(P::Double(), 0, 8),
                      "Ogden moduli mu_p [Pa] of the " + n +
                          " (mu_p alpha_p > 0), comma-separated.");
    prm.declare_entry(n + "_ogden_alpha", "", P::List(P::Double(), 0, 8),
                      "Ogden exponents alpha_p [1] of the " + n + ", one per mu_p.");
  }
  prm.declare_entry("matrix_shear_modulus", "1e9", P::Double(0.), "G of phase 0 [Pa] (> 0).");
  prm.declare_entry("matrix_bulk_modulus", "2.5e9", P::Double(0.),
                    "K of phase 0 [Pa] (> 2G/3: a positive Lame constant is not required, "
                    "K > 0 is).");
  prm.declare_entry("inclusion_shear_modulus", "1e10", P::Double(0.), "G of phase 1 [Pa] (> 0).");
  prm.declare_entry("inclusion_bulk_modulus", "2.5e10", P::Double(0.), "K of phase 1 [Pa] (> 0).");
  prm.declare_entry("hdf5_file", "", P::Anything(), "type = hdf5: file with the phase-id array.");
  prm.declare_entry("hdf5_dataset", "/phase", P::Anything(), "type = hdf5: its dataset.");
  prm.leave_subsection();
  prm.enter_subsection("finite_strain");
  prm.declare_entry("max_stretch", "1.2", P::Double(0.5, 3.),
                    "Final mean stretch lambda along x (tension > 1, compression < 1; != 1).");
  prm.declare_entry("load_steps", "4", P::Integer(1, 1000),
                    "Equal stretch steps (responses are reported at each).");
  prm.declare_entry("max_step_halvings", "8", P::Integer(0, 30),
                    "A step whose Newton (or lateral-stretch) iteration does not converge is "
                    "restored and cut in half, up to this many times; then what happens is "
                    "finite_strain/stop_on_failure's.");
  prm.declare_entry("stop_on_failure", "false", P::Bool(),
                    "A condition of a window that does not converge past max_step_halvings: "
                    "false, that window's response under that condition ends there (NaN for the "
                    "steps it did not reach; the statistics of each step are over the windows "
                    "that reached it, the report counts the others); true, the run stops with "
                    "the error naming the step.");
  prm.declare_entry("max_newton_iterations", "30", P::Integer(1, 1000),
                    "Newton iterations an increment may take before it counts as not "
                    "converged (and is cut in half).");
  prm.declare_entry("linear_solver", "automatic", P::Selection("automatic|direct|iterative"),
                    "Newton's linear systems: direct (UMFPACK), iterative (CG + ML AMG with the "
                    "rigid modes, relative residual 1e-12), automatic (direct in 2D and for 3D "
                    "windows of at most 3000 DoFs, else iterative).");
  prm.leave_subsection();
}

Phase neo_hookean(const std::string& name, double G, double K) {
  Phase p;
  p.name = name;
  p.shear_modulus = G;
  p.bulk_modulus = K;
  p.conductivity = K;
  return p;
}

// microstructure/<name>_model and its parameters (inside the subsection)
Phase read_phase(ParameterHandler& prm, const std::string& name) {
  const std::string model = prm.get(name + "_model");
  const double K = prm.get_double(name + "_bulk_modulus");
  if (model == "neo_hookean") return neo_hookean(name, prm.get_double(name + "_shear_modulus"), K);
  const auto mu = parse_double_list(prm.get(name + "_ogden_mu"));
  const auto alpha = parse_double_list(prm.get(name + "_ogden_alpha"));
  const std::string pre = "microstructure/" + name;
  if (mu.empty()) throw InvalidParameter(pre + "_ogden_mu", "", "at least one Ogden term");
  if (alpha.size() != mu.size())
    throw InvalidParameter(pre + "_ogden_alpha", prm.get(name + "_ogden_alpha"),
                           std::to_string(mu.size()) + " exponents (one per " + name +
                               "_ogden_mu)");
  try {
    return Phase::ogden_phase(name, mu, alpha, K, model == "ogden_isochoric");
  } catch (const InvalidParameter& e) {
    // name the workflow's parameter (e.g. microstructure/matrix_ogden_mu)
    std::string p = e.parameter();
    p.replace(0, name.size() + 1, pre + "_");
    throw InvalidParameter(p, e.value(), e.allowed());
  }
}

std::string describe(const Phase& p) {
  std::ostringstream s;
  s << std::setprecision(5);
  if (!p.ogden()) {
    s << "neo-Hookean G = " << p.shear_modulus << ", K = " << p.bulk_modulus << " Pa";
    return s.str();
  }
  s << (p.ogden_isochoric ? "Ogden (isochoric form)" : "Ogden (coupled form)") << " mu = (";
  for (std::size_t i = 0; i < p.ogden_mu.size(); ++i) s << (i ? ", " : "") << p.ogden_mu[i];
  s << ") Pa, alpha = (";
  for (std::size_t i = 0; i < p.ogden_alpha.size(); ++i) s << (i ? ", " : "") << p.ogden_alpha[i];
  s << "), K = " << p.bulk_modulus << " Pa (initial G = " << p.shear_modulus << " Pa)";
  return s.str();
}

// What the outputs need of a finished ensemble: the set-up and every window's values (buf:
// per window the inclusion fraction, dofs, then per BC: per step P11, W, lateral stretch, HM;
// seconds; per step Newton iterations, increments, lateral stretch along z).
struct Solved {
  const std::string& type;
  int dim;
  double p;
  std::size_t d;
  const Phase &matrix, &inclusion;
  const FiniteStrainOptions& fo;
  const std::vector<std::size_t>& deltas;
  const std::vector<BoundaryCondition>& bcs;
  std::size_t Nw, ns, per_bc, per_window;
  bool plots;
  const std::vector<double>& buf;
};

// the applied stretch of each load step
std::vector<double> stretches(const FiniteStrainOptions& fo, std::size_t ns) {
  std::vector<double> stretch(ns);
  for (std::size_t k = 0; k < ns; ++k)
    stretch[k] = 1. + double(k) * (fo.max_stretch - 1.) / double(fo.load_steps);
  return stretch;
}

// naive averaging: the homogeneous window of volume-averaged initial G and K, with the matrix's
// law (an Ogden matrix keeps its exponents, its moduli mu_p scaled to the averaged G)
Phase naive_phase(const Solved& sv) {
  const double p = sv.p;
  const double G = (1. - p) * sv.matrix.shear_modulus + p * sv.inclusion.shear_modulus,
               K = (1. - p) * sv.matrix.bulk_modulus + p * sv.inclusion.bulk_modulus;
  if (!sv.matrix.ogden()) return neo_hookean("naive", G, K);
  std::vector<double> mu = sv.matrix.ogden_mu;
  for (auto& m : mu) m *= G / sv.matrix.shear_modulus;
  return Phase::ogden_phase("naive", mu, sv.matrix.ogden_alpha, K, sv.matrix.ogden_isochoric);
}

// window r of delta di under BC b: P11, W, lateral stretch, Hill-Mandel per step, seconds
const double* bc_values(const Solved& sv, std::size_t di, std::size_t r, std::size_t b) {
  return sv.buf.data() + (di * sv.Nw + r) * sv.per_window + 2 + b * sv.per_bc;
}

struct Final {
  double P = 0., Pci = 0., W = 0., Wci = 0.;
};

// table.csv's text, the final step's rows per (bc, delta), the largest Hill-Mandel residual
struct Tables {
  std::string csv;
  std::vector<std::vector<Final>> final_rows;
  double hm_max = 0.;
};

Tables tables(const Solved& sv) {
  const auto& [matrix, inclusion, fo, deltas, bcs] =
      std::tie(sv.matrix, sv.inclusion, sv.fo, sv.deltas, sv.bcs);
  const double p = sv.p;
  const std::size_t Nw = sv.Nw, ns = sv.ns, nb = bcs.size();
  auto slot = [&](std::size_t di, std::size_t r, std::size_t b) { return bc_values(sv, di, r, b); };
  const auto stretch = stretches(fo, ns);
  const std::vector<Phase> phases{matrix, inclusion};
  const Phase naive = naive_phase(sv);
  std::ostringstream csv;
  csv << "bc,delta,stretch,windows,nominal_stress_Pa,ci95_Pa,energy_J_m3,energy_ci95_J_m3,"
         "lateral_stretch,max_hill_mandel,seconds_per_window,affine_bound_energy_J_m3,"
         "naive_nominal_stress_Pa,naive_energy_J_m3,newton_iterations_mean,"
         "newton_iterations_max,increments_max\n"
      << std::setprecision(10);
  std::vector<std::vector<Final>> final_rows(nb, std::vector<Final>(deltas.size()));
  double hm_max = 0.;
  for (std::size_t b = 0; b < nb; ++b)
    for (std::size_t di = 0; di < deltas.size(); ++di) {
      double secs = 0.;
      for (std::size_t r = 0; r < Nw; ++r) secs += slot(di, r, b)[4 * ns] / double(Nw);
      for (std::size_t k = 1; k < ns; ++k) {
        std::vector<double> Pk, Wk;
        double lat = 0., hm = 0., its_mean = 0., its_max = 0., incs_max = 0.;
        std::size_t reached = 0; // windows that reached this step (stop_on_failure = false)
        for (std::size_t r = 0; r < Nw; ++r) reached += std::isfinite(slot(di, r, b)[k]);
        for (std::size_t r = 0; r < Nw; ++r) {
          const double* o = slot(di, r, b);
          if (!std::isfinite(o[k])) continue;
          Pk.push_back(o[k]);
          Wk.push_back(o[ns + k]);
          lat += o[2 * ns + k] / double(reached);
          hm = std::max(hm, o[3 * ns + k]);
          its_mean += o[4 * ns + 1 + k] / double(Nw);
          its_max = std::max(its_max, o[4 * ns + 1 + k]);
          incs_max = std::max(incs_max, o[5 * ns + 1 + k]);
        }
        hm_max = std::max(hm_max, hm);
        const auto sp = randomfields::summarize(Pk), sw = randomfields::summarize(Wk);
        if (reached == 0) lat = NAN;
        const double pci = reached > 1 ? sp.ci95 : NAN, wci = reached > 1 ? sw.ci95 : NAN;
        csv << to_string(bcs[b]) << "," << deltas[di] << "," << stretch[k] << "," << reached << ","
            << sp.mean << "," << pci << "," << sw.mean << "," << wci << "," << lat << "," << hm
            << "," << secs << "," << affine_uniaxial(stretch[k], phases, {1. - p, p}, sv.dim).energy
            << "," << affine_uniaxial(stretch[k], {naive}, {1.}, sv.dim).nominal_stress << ","
            << affine_uniaxial(stretch[k], {naive}, {1.}, sv.dim).energy << "," << its_mean << ","
            << its_max << "," << incs_max << "\n";
        if (k + 1 == ns) final_rows[b][di] = {sp.mean, pci, sw.mean, wci};
      }
    }

  return {csv.str(), final_rows, hm_max};
}

// every window's response
void write_windows_h5(App& app, const Solved& sv) {
  const auto& [fo, deltas, bcs, buf] = std::tie(sv.fo, sv.deltas, sv.bcs, sv.buf);
  const std::size_t Nw = sv.Nw, ns = sv.ns, per_window = sv.per_window, nb = bcs.size();
  auto slot = [&](std::size_t di, std::size_t r, std::size_t b) { return bc_values(sv, di, r, b); };
  const auto stretch = stretches(fo, ns);
  auto f = h5::File::create(app.output("windows.h5").string());
  const std::size_t total = deltas.size() * Nw;
  std::vector<double> frac;
  for (std::size_t w = 0; w < total; ++w) frac.push_back(buf[w * per_window]);
  write_window_rows(f, deltas, std::vector<std::size_t>(deltas.size(), Nw));
  f.write("/inclusion_fraction", frac, {"1", "inclusion volume fraction of each window"});
  f.write("/stretch", stretch, {"1", "applied axial stretch lambda of each load step"});
  for (std::size_t b = 0; b < nb; ++b) {
    std::vector<double> P11, W, lat, hm, its, incs, latz;
    for (std::size_t di = 0; di < deltas.size(); ++di)
      for (std::size_t r = 0; r < Nw; ++r) {
        const double* o = slot(di, r, b);
        P11.insert(P11.end(), o, o + ns);
        W.insert(W.end(), o + ns, o + 2 * ns);
        lat.insert(lat.end(), o + 2 * ns, o + 3 * ns);
        hm.insert(hm.end(), o + 3 * ns, o + 4 * ns);
        its.insert(its.end(), o + 4 * ns + 1, o + 5 * ns + 1);
        incs.insert(incs.end(), o + 5 * ns + 1, o + 6 * ns + 1);
        latz.insert(latz.end(), o + 6 * ns + 1, o + 7 * ns + 1);
      }
    std::ostringstream gs;
    gs << "/" << to_string(bcs[b]) << "/";
    const std::string g = gs.str();
    const std::string per = " of each window under " + to_string(bcs[b]) +
                            " boundary conditions at each stretch (windows, steps)";
    f.write(g + "nominal_stress", {total, ns}, P11.data(),
            {"Pa", "volume-averaged nominal (first Piola-Kirchhoff) stress P_11" + per});
    f.write(g + "energy", {total, ns}, W.data(),
            {"J/m^3", "volume-averaged stored energy density W" + per});
    f.write(g + "lateral_stretch", {total, ns}, lat.data(),
            {"1", "mean lateral stretch (uniaxial stress: lateral faces free)" + per});
    f.write(g + "newton_iterations", {total, ns}, its.data(),
            {"1", "Newton iterations of each step, summed over its increments and the lateral-"
                  "stretch or dead-load iterations" +
                      per});
    f.write(g + "increments", {total, ns}, incs.data(),
            {"1", "increments of each step (1; more where a step was cut in half)" + per});
    if (sv.dim == 3)
      f.write(g + "lateral_stretch_z", {total, ns}, latz.data(),
              {"1", "mean lateral stretch <F>_33" + per});
    f.write(g + "hill_mandel", {total, ns}, hm.data(),
            {"1", "|<P : dF> - P_11 dlambda| / |P_11 dlambda|, the relative Hill-Mandel "
                  "residual (0 exactly)" +
                      per});
  }
  f.attribute("/", "description",
              "Per-window uniaxial-stress responses of finite_strain_bounds: /<bc>/"
              "nominal_stress [Pa], /energy [J/m^3], /lateral_stretch (3D: and "
              "/lateral_stretch_z), /hill_mandel, /newton_iterations, /increments have "
              "shape (windows, steps) at /stretch; row i belongs to /delta[i], "
              "/realization[i].");
  f.attribute("/", "parameters", app.resolved_parameters());
  f.commit();
}

std::string summary_json(const Solved& sv, const Tables& t, int ranks) {
  const auto& [type, matrix, inclusion, fo] = std::tie(sv.type, sv.matrix, sv.inclusion, sv.fo);
  const double p = sv.p, hm_max = t.hm_max;
  const std::vector<Phase> phases{matrix, inclusion};
  const Phase naive = naive_phase(sv);
  const auto vb = affine_uniaxial(fo.max_stretch, phases, {1. - p, p}, sv.dim);
  const auto nv = affine_uniaxial(fo.max_stretch, {naive}, {1.}, sv.dim);
  return json_object({{"workflow", json_string("finite_strain_bounds")},
                      {"dim", std::to_string(sv.dim)},
                      {"naive_energy_at_max_stretch", json_number(nv.energy)},
                      {"git_revision", json_string(git_revision())},
                      {"microstructure", json_string(type)},
                      {"inclusion_fraction", json_number(p)},
                      {"max_stretch", json_number(fo.max_stretch)},
                      {"affine_bound_energy_at_max_stretch", json_number(vb.energy)},
                      {"naive_nominal_stress_at_max_stretch", json_number(nv.nominal_stress)},
                      {"max_hill_mandel", json_number(hm_max)},
                      {"ranks", std::to_string(ranks)}}) +
         "\n";
}

std::string report_md(const Solved& sv, const Tables& t, int ranks, bool figs) {
  const auto& [type, matrix, inclusion, fo, deltas, bcs] =
      std::tie(sv.type, sv.matrix, sv.inclusion, sv.fo, sv.deltas, sv.bcs);
  const double p = sv.p, hm_max = t.hm_max;
  const std::size_t d = sv.d, Nw = sv.Nw, nb = bcs.size(), ns = sv.ns;
  const auto& final_rows = t.final_rows;
  const std::vector<Phase> phases{matrix, inclusion};
  const Phase naive = naive_phase(sv);
  const auto vb = affine_uniaxial(fo.max_stretch, phases, {1. - p, p}, sv.dim);
  const auto nv = affine_uniaxial(fo.max_stretch, {naive}, {1.}, sv.dim);
  // windows whose condition stopped short (finite_strain/stop_on_failure = false)
  std::ostringstream failed;
  for (std::size_t b = 0; b < nb; ++b)
    for (std::size_t di = 0; di < deltas.size(); ++di) {
      std::size_t n = 0;
      for (std::size_t r = 0; r < Nw; ++r) n += !std::isfinite(bc_values(sv, di, r, b)[ns - 1]);
      if (n)
        failed << (failed.str().empty() ? "" : "; ") << n << " of " << Nw << " under "
               << to_string(bcs[b]) << " at delta = " << deltas[di];
    }
  const std::string failed_note =
      failed.str().empty()
          ? std::string()
          : "Windows that did not reach lambda = " + format_double(fo.max_stretch) + ": " +
                failed.str() +
                " (Newton did not converge past finite_strain/max_step_halvings; the log names "
                "each window and stretch). Their unreached steps are left out of the "
                "statistics: table.csv's `windows` column counts the windows kept.\n\n";
  std::ostringstream md;
  md << std::setprecision(5);
  md << "# finite_strain_bounds: finite-elasticity bounds (paper Fig. 4c)\n\n"
     << "Microstructure `" << type << "`, "
     << (sv.dim == 2 ? "2D plane strain (pixels)" : "3D (voxels, hexahedra)")
     << ", inclusion fraction " << p << ", grain " << d << " pixels. Matrix: " << describe(matrix)
     << ". Inclusions: " << describe(inclusion)
     << ". Uniaxial stress to lambda = " << fo.max_stretch << " in " << fo.load_steps << " steps; "
     << Nw << " windows per delta; " << ranks << " MPI rank(s) x " << omp_get_max_threads()
     << " thread(s); git " << git_revision() << ".\n\n"
     << "Conditions (`homogenization/include/periscale/homogenization/finite_strain.h`): d "
        "(affine), dt (normal displacement on the x faces), t (dead load); each minimizes <W> "
        "over nested sets at the same <F>_11 = lambda, so W^d >= W^dt >= W^t per window. The "
        "paper's Fig. 4c (neo-Hookean inclusions in an Ogden-type matrix under uniaxial "
        "loading) shows such a hierarchy without numbers to compare with. Naive averaging = "
        "the homogeneous window of volume-averaged initial G and K with the matrix's law (an "
        "Ogden matrix keeps its exponents); the affine bound = every phase at the same F (an "
        "upper bound on <W^d>).\n\n"
     << "At lambda = " << fo.max_stretch << ": affine-bound energy " << vb.energy
     << " J/m^3 (nominal stress " << vb.nominal_stress << " Pa); naive nominal stress "
     << nv.nominal_stress << " Pa (energy " << nv.energy
     << " J/m^3). Largest Hill-Mandel residual |<P:dF> - Pbar dlambda| / |Pbar dlambda| over "
        "all windows and steps: "
     << hm_max << ".\n\n"
     << failed_note
     << "| BC | delta | P11 [Pa] | 95 % CI | <W> [J/m^3] | 95 % CI | s per window |\n"
        "|---|---|---|---|---|---|---|\n";
  for (std::size_t b = 0; b < nb; ++b)
    for (std::size_t di = 0; di < deltas.size(); ++di) {
      const auto& fr = final_rows[b][di];
      double secs = 0.;
      for (std::size_t r = 0; r < Nw; ++r) secs += bc_values(sv, di, r, b)[4 * ns] / double(Nw);
      md << "| " << to_string(bcs[b]) << " | " << deltas[di] << " | " << fr.P << " | " << fr.Pci
         << " | " << fr.W << " | " << fr.Wci << " | " << secs << " |\n";
    }
  md << "| affine | - | " << vb.nominal_stress << " | - | " << vb.energy << " | - | - |\n"
     << "| naive | - | " << nv.nominal_stress << " | - | " << nv.energy << " | - | - |\n\n"
     << "Newton's convergence per step (delta = " << deltas.back()
     << "): mean / largest iterations over the windows (each step's iterations summed over "
        "its lateral-stretch or dead-load evaluations) and the most increments a step took "
        "(1: not cut).\n\n| step | lambda |";
  for (auto bc : bcs) md << " " << to_string(bc) << " |";
  md << "\n|---|---|";
  for (std::size_t b = 0; b < nb; ++b) md << "---|";
  md << "\n";
  for (std::size_t k = 1; k < ns; ++k) {
    md << "| " << k << " | " << 1. + double(k) * (fo.max_stretch - 1.) / double(fo.load_steps)
       << " |";
    for (std::size_t b = 0; b < nb; ++b) {
      double mean = 0., mx = 0., inc = 0.;
      for (std::size_t r = 0; r < Nw; ++r) {
        const double* o = bc_values(sv, deltas.size() - 1, r, b);
        mean += o[4 * ns + 1 + k] / double(Nw);
        mx = std::max(mx, o[4 * ns + 1 + k]);
        inc = std::max(inc, o[5 * ns + 1 + k]);
      }
      md << " " << mean << " / " << mx << " (" << inc << ") |";
    }
    md << "\n";
  }
  md << "\n"
     << (figs ? "![Stress-stretch responses and the hierarchy against delta](hierarchy.png)\n\n"
              : "(no figures)\n\n")
     << "Files: `table.csv` (every step), `summary.json`, `windows.h5` (every window's "
        "response), `parameters.prm`.\n";
  return md.str();
}

// table.csv, windows.h5, summary.json, the figures, report.md (rank 0)
void write_outputs(App& app, const Solved& sv, int ranks) {
  const Tables t = tables(sv);
  write_windows_h5(app, sv);
  h5::write_text_atomic(app.output("table.csv").string(), t.csv);
  h5::write_text_atomic(app.output("summary.json").string(), summary_json(sv, t, ranks));
  const bool figs =
      sv.plots && run_plot_script("plot_finite_strain.py", {app.output_dir().string()});
  h5::write_text_atomic(app.output("report.md").string(), report_md(sv, t, ranks, figs));
  std::cerr << "[finite_strain_bounds] wrote " << app.output("report.md").string() << std::endl;
}

bool run(App& app, const WindowEnsemble& ensemble, const MpiSession& mpi) {
  const int rank = mpi.rank(), ranks = mpi.ranks();
  auto& prm = app.prm;
  prm.enter_subsection("microstructure");
  const std::string type = prm.get("type");
  const double p = prm.get_double("inclusion_fraction");
  const std::size_t d = std::size_t(prm.get_integer("grain_pixels"));
  int dim = prm.get_integer("dim");
  const std::string h5file = prm.get("hdf5_file"), h5set = prm.get("hdf5_dataset");
  prm.leave_subsection();
  prm.enter_subsection("microstructure");
  const double moduli[4] = {
      prm.get_double("matrix_shear_modulus"), prm.get_double("matrix_bulk_modulus"),
      prm.get_double("inclusion_shear_modulus"), prm.get_double("inclusion_bulk_modulus")};
  prm.leave_subsection();
  for (const auto& [key, v] :
       {std::pair{"matrix_shear_modulus", moduli[0]}, std::pair{"matrix_bulk_modulus", moduli[1]},
        std::pair{"inclusion_shear_modulus", moduli[2]},
        std::pair{"inclusion_bulk_modulus", moduli[3]}})
    require_in_range(std::string("microstructure/") + key, v, 0., 1e15, true);
  prm.enter_subsection("microstructure");
  const Phase matrix = read_phase(prm, "matrix"), inclusion = read_phase(prm, "inclusion");
  prm.leave_subsection();
  if (type == "inclusions") require_in_range("microstructure/inclusion_fraction", p, 0., 0.6);
  FiniteStrainOptions fo;
  prm.enter_subsection("finite_strain");
  fo.max_stretch = prm.get_double("max_stretch");
  fo.load_steps = prm.get_integer("load_steps");
  fo.max_step_halvings = prm.get_integer("max_step_halvings");
  fo.max_newton_iterations = prm.get_integer("max_newton_iterations");
  fo.stop_on_failure = prm.get_bool("stop_on_failure");
  const std::string solver = prm.get("linear_solver");
  fo.linear_solver = solver == "direct"      ? FiniteStrainOptions::LinearSolver::direct
                     : solver == "iterative" ? FiniteStrainOptions::LinearSolver::iterative
                                             : FiniteStrainOptions::LinearSolver::automatic;
  prm.leave_subsection();
  if (fo.max_stretch == 1.)
    throw InvalidParameter("finite_strain/max_stretch", "1", "!= 1 (no load)");
  std::vector<std::size_t> deltas = ensemble.deltas;
  const std::size_t N = ensemble.realizations;
  const std::uint64_t seed = ensemble.seed;
  std::vector<BoundaryCondition> bcs;
  for (const auto& s : ensemble.boundary_conditions)
    bcs.push_back(boundary_condition_names.parse(s, "study/boundary_conditions"));
  const bool plots = ensemble.plots;
  if (type == "hdf5") {
    if (h5file.empty()) throw InvalidParameter("microstructure/hdf5_file", "", "a file");
    deltas = {1};
  }
  const std::size_t max_delta = *std::max_element(deltas.begin(), deltas.end());
  auto make = [&](std::size_t delta, std::uint64_t r) -> Microstructure {
    const std::uint64_t s = randomfields::stream_key(seed, delta, r);
    if (type == "hdf5") return read_microstructure_h5(h5file, h5set, {matrix, inclusion}, 1.);
    if (type == "checkerboard") return random_checkerboard(dim, delta, d, p, matrix, inclusion, s);
    // cut from a periodic RSA box with a one-grain margin: disks straddle the window's edges as
    // in the bulk, and the centre density is uniform (see random_inclusions)
    // one box size for every delta (that of the largest window), so every window comes from
    // the same medium
    const std::size_t n = delta * d, big = (max_delta + 2) * d, off = (big - n) / 2;
    return random_inclusions(dim, big, 0.5 * double(d), p, matrix, inclusion, s, true)
        .window({off, off, off}, {n, n, n});
  };
  if (type == "hdf5") dim = make(deltas[0], 0).dim;
  validate_finite_strain(make(deltas[0], 0), fo); // checks the set-up first
  const std::size_t Nw = type == "hdf5" ? 1 : N, nb = bcs.size(),
                    ns = std::size_t(fo.load_steps) + 1;
  // per window: inclusion fraction, dofs, then per BC: per step P11, W, lateral, HM; seconds;
  // per step Newton iterations, increments, lateral along z
  const std::size_t per_bc = 7 * ns + 1, per_window = 2 + nb * per_bc;
  const auto jobs = WindowEnsemble{deltas, N, seed, {}, plots}.jobs(Nw); // (delta, realization)
  const auto buf = run_spread(jobs.size(), per_window, "windows", [&](std::size_t j, double* out) {
    const auto m = make(deltas[jobs[j].first], jobs[j].second);
    const auto w = solve_finite_strain_window(m, fo, bcs);
    for (const auto& s : w.responses)
      if (!s.failure.empty())
        std::cerr << "[finite_strain_bounds] window delta = " << deltas[jobs[j].first] << ", r"
                  << jobs[j].second << ": " << to_string(s.bc)
                  << " stopped at lambda = " << s.failed_at_stretch << ": " << s.failure
                  << std::endl;
    out[0] = m.volume_fraction(1);
    out[1] = double(w.dofs);
    for (std::size_t b = 0; b < nb; ++b) {
      const auto& s = w.responses[b];
      double* o = out + 2 + b * per_bc;
      for (std::size_t k = 0; k < ns; ++k) {
        o[k] = s.nominal_stress[k];
        o[ns + k] = s.energy[k];
        o[2 * ns + k] = s.lateral_stretch[k];
        o[3 * ns + k] = s.hill_mandel[k];
        o[4 * ns + 1 + k] = double(s.newton_iterations[k]);
        o[5 * ns + 1 + k] = double(s.increments[k]);
        o[6 * ns + 1 + k] = s.lateral_stretch_z[k];
      }
      o[4 * ns] = s.seconds;
    }
  });
  if (rank != 0) return false;
  write_outputs(
      app,
      {type, dim, p, d, matrix, inclusion, fo, deltas, bcs, Nw, ns, per_bc, per_window, plots, buf},
      ranks);
  return true;
}

} // namespace

int main(int argc, char** argv) {
  WindowStudyDefinition def;
  def.name = "finite_strain_bounds";
  def.description = "scale-dependent bounds on the finite-strain response of random "
                    "hyperelastic (neo-Hookean, Ogden) composites, 2D or 3D (paper Fig. 4c)";
  def.ensemble.realizations = "8";
  def.ensemble.boundary_conditions = "d, dt, t";
  def.ensemble.boundary_conditions_allowed = boundary_condition_names.allowed();
  def.ensemble.boundary_conditions_doc =
      "d: affine displacement (lateral stretch free, upper); dt: normal displacement on the x "
      "faces, free y faces; t: dead-load traction (lower).";
  def.declare = declare;
  def.run = run;
  return run_window_study(argc, argv, def);
}

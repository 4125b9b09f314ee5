// bounds_convergence's outputs: table.csv and summary.json (every mean with its CI beside the
// naive and classical bounds), windows.h5 (every window's tensors), the figures and report.md.
#include "bounds_outputs.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/homogenization/bounds.h"
#include "periscale/randomfields/statistics.h"

#include <iomanip>
#include <iostream>
#include <sstream>
#include <tuple>

namespace periscale::workflows::bounds {

using namespace periscale::homogenization;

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

namespace {

double phase1_fraction(const Ensemble& ens, std::size_t di) {
  if (ens.nphases < 2) return double(NAN);
  const std::size_t n = ens.store[di].size() / ens.per_window;
  double f = 0.;
  for (std::size_t r = 0; r < n; ++r) f += ens.store[di][r * ens.per_window + 1];
  return f / double(n);
}

// table.csv's text, summary.json's result items and report.md's elastic rows
struct Tables {
  std::string csv;
  std::vector<std::string> items, elastic_rows;
};

Tables tables(const BoundsSetup& su, const Ensemble& ens) {
  const auto& [dim, deltas, physics, bcs] = std::tie(su.dim, su.deltas, su.physics, su.bcs);
  const auto& [dofs, naive_a, naive_h] = std::tie(ens.dofs, ens.naive_a, ens.naive_h);
  const auto& stats = ens.stats;
  const auto& store = ens.store;
  const std::size_t per_window = ens.per_window;
  auto count = [&](std::size_t di) { return store[di].size() / per_window; };
  auto phase1_fraction = [&](std::size_t di) { return bounds::phase1_fraction(ens, di); };
  std::ostringstream csv;
  csv << "physics,bc,delta,windows,dofs,component,ensemble_mean,sd,ci95,naive_arithmetic,"
         "naive_harmonic,ensemble_minus_naive_arithmetic,max_abs_hill_mandel,"
         "seconds_per_window,independent_samples,mean_phase1_fraction,max_asymmetry\n"
      << std::setprecision(10);
  std::vector<std::string> items, elastic_rows;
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

  return {csv.str(), items, elastic_rows};
}

void write_windows_h5(App& app, const BoundsSetup& su, const Ensemble& ens) {
  const auto& [dim, deltas, physics, bcs, antithetic] =
      std::tie(su.dim, su.deltas, su.physics, su.bcs, su.antithetic);
  const std::size_t nphases = ens.nphases, per_window = ens.per_window;
  const auto& store = ens.store;
  auto count = [&](std::size_t di) { return store[di].size() / per_window; };
  const auto& slot_offset = ens.slot_offset;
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
      std::string g = "/"; // (appended: GCC 12 -Wrestrict false positive on a + chain here)
      g.append(to_string(physics[pi])).append("/").append(to_string(bcs[bi])).append("/");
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

// the classical references: scalar Voigt, Reuss, Hashin-Shtrikman (and the exact 2D 50/50
// checkerboard), elastic Hashin-Shtrikman for isotropic phases
struct References {
  double hs_lo = NAN, hs_hi = NAN, scalar_voigt = NAN, scalar_reuss = NAN;
  bool exact = false, isotropic = false;
  IsotropicBounds hse;
};

References references(const BoundsSetup& su, const Ensemble& ens) {
  const auto& [type, dim, p, phases, fractions] =
      std::tie(su.type, su.dim, su.p, su.phases, su.fractions);
  const auto& [avg, harm] = std::tie(ens.avg, ens.harm);
  References ref;
  std::tie(ref.hs_lo, ref.hs_hi) = hashin_shtrikman(
      [&] {
        std::vector<double> k;
        for (const auto& q : phases) k.push_back(q.conductivity);
        return k;
      }(),
      fractions, dim);
  ref.scalar_voigt = avg.conductivity;
  ref.scalar_reuss = harm.conductivity;
  ref.exact = type == "checkerboard" && dim == 2 && p == 0.5;
  // elastic HS bounds hold for isotropic phases (not the cubic grains of the polycrystal)
  ref.isotropic = type != "polycrystal";
  std::vector<double> Ks, Gs;
  for (const auto& q : phases) {
    Ks.push_back(q.bulk_modulus);
    Gs.push_back(q.shear_modulus);
  }
  ref.hse = hashin_shtrikman_elastic(Ks, Gs, fractions, dim);
  return ref;
}

std::string summary_json(const BoundsSetup& su, const Ensemble& ens, const References& ref,
                         const Tables& t, int ranks) {
  const auto& [type, dim, p, a, b, deltas, N_max, batch, target_ci] =
      std::tie(su.type, su.dim, su.p, su.a, su.b, su.deltas, su.N_max, su.batch, su.target_ci);
  const auto& [phases, fractions, antithetic, contrast] =
      std::tie(su.phases, su.fractions, su.antithetic, su.contrast);
  const auto& [scalar_voigt, scalar_reuss, hs_lo, hs_hi, exact, isotropic, hse] = std::tie(
      ref.scalar_voigt, ref.scalar_reuss, ref.hs_lo, ref.hs_hi, ref.exact, ref.isotropic, ref.hse);
  const auto& reached = ens.reached;
  const std::size_t Nw = ens.windows_first;
  const std::size_t per_window = ens.per_window;
  const auto& store = ens.store;
  auto count = [&](std::size_t di) { return store[di].size() / per_window; };
  auto phase1_fraction = [&](std::size_t di) { return bounds::phase1_fraction(ens, di); };
  const auto& items = t.items;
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
  return json_object(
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
}

std::string report_md(const BoundsSetup& su, const Ensemble& ens, const References& ref,
                      const Tables& t, int ranks, bool figs) {
  const auto& [type, dim, p, a, b, deltas, N_max, batch, target_ci] =
      std::tie(su.type, su.dim, su.p, su.a, su.b, su.deltas, su.N_max, su.batch, su.target_ci);
  const auto& [wo, phases, fractions, antithetic, contrast, ppg] =
      std::tie(su.wo, su.phases, su.fractions, su.antithetic, su.contrast, su.ppg);
  const auto& [scalar_voigt, scalar_reuss, hs_lo, hs_hi, exact, isotropic, hse] = std::tie(
      ref.scalar_voigt, ref.scalar_reuss, ref.hs_lo, ref.hs_hi, ref.exact, ref.isotropic, ref.hse);
  const auto& reached = ens.reached;
  const std::size_t Nw = ens.windows_first;
  const std::size_t per_window = ens.per_window;
  const auto& store = ens.store;
  auto count = [&](std::size_t di) { return store[di].size() / per_window; };
  auto phase1_fraction = [&](std::size_t di) { return bounds::phase1_fraction(ens, di); };
  const auto& [csv, elastic_rows] = std::tie(t.csv, t.elastic_rows);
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
    std::istringstream in(csv);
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
  return md.str();
}

} // namespace

bool write_outputs(App& app, const BoundsSetup& su, const Ensemble& ens, int ranks) {
  const Tables t = tables(su, ens);
  write_windows_h5(app, su, ens);
  const References ref = references(su, ens);
  h5::write_text_atomic(app.output("table.csv").string(), t.csv);
  h5::write_text_atomic(app.output("summary.json").string(),
                        summary_json(su, ens, ref, t, ranks) + "\n");
  const bool figs = su.plots && run_plot_script("plot_bounds.py", {app.output_dir().string()});
  h5::write_text_atomic(app.output("report.md").string(), report_md(su, ens, ref, t, ranks, figs));
  std::cerr << "[bounds_convergence] wrote " << app.output("report.md").string() << std::endl;
  return true;
}

} // namespace periscale::workflows::bounds

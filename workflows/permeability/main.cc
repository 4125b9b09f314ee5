// Workflow permeability_bounds (paper Fig. 4b analog): ensembles of porous windows of size
// delta = L/d (d: the solid grain diameter or the correlation length of the thresholded field)
// solved for Stokes flow in the pores and Brinkman flow in a permeable solid under the pressure
// condition (upper bound), the periodic condition (an estimate between the bounds) and the
// uniform-velocity condition (lower bound); the formulation and why these are bounds:
// homogenization/include/periscale/homogenization/permeability.h. The hierarchy
// <k^v_delta> <= ... <= k_eff <= ... <= <k^p_delta> is reported against delta with 95 % CIs.
// Windows are spread over MPI ranks (round robin) and over OpenMP threads inside a rank; every
// window's result lands in a fixed slot, so the numbers do not depend on ranks or threads.
#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/homogenization/bounds.h"
#include "periscale/homogenization/permeability.h"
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
  prm.declare_entry("type", "inclusions", P::Selection("inclusions|random_field|hdf5"),
                    "Porous medium: inclusions = random non-overlapping solid disks (2D) or "
                    "spheres (3D) of diameter grain_pixels in pore fluid, up to solid_fraction "
                    "(random sequential addition); random_field = solid where a Gaussian field "
                    "(powered-exponential correlation, length grain_pixels) exceeds its "
                    "1 - solid_fraction quantile; hdf5 = one window from hdf5_file (phase id 0 "
                    "pore, 1 solid).");
  prm.declare_entry("dim", "2", P::Integer(2, 3), "Space dimension.");
  prm.declare_entry("solid_fraction", "0.3", P::Double(0., 0.6),
                    "Solid volume fraction 1 - porosity (inclusions: at most 0.6).");
  prm.declare_entry("grain_pixels", "8", P::Integer(2),
                    "Grain size d in pixels (disk diameter, or correlation length); a window of "
                    "delta has delta * grain_pixels pixels per edge.");
  prm.declare_entry("pixel_size", "1e-5", P::Double(1e-12, 1.),
                    "Pixel edge [m], in [1e-12, 1] (a picometre to a metre; beyond, the "
                    "permeabilities, which scale with its square, leave double range); "
                    "permeabilities scale with its square.");
  prm.declare_entry("hdf5_file", "", P::Anything(), "type = hdf5: file with the phase-id array.");
  prm.declare_entry("hdf5_dataset", "/phase", P::Anything(), "type = hdf5: its dataset.");
  prm.leave_subsection();
  prm.enter_subsection("permeability");
  prm.declare_entry("solid_permeability", "1e-13", P::Double(0.),
                    "Permeability of the solid phase [m^2] (Brinkman term mu/kappa). 0 makes it "
                    "impermeable (no-slip walls); the velocity (lower-bound) condition needs a "
                    "value > 0, and its bound falls to 0 as this does. The default is 1e-3 "
                    "pixel^2 at the default pixel size.");
  prm.leave_subsection();
  prm.enter_subsection("window");
  prm.declare_entry("elements_per_pixel", "1", P::Integer(1, 16),
                    "Q2/Q1 Taylor-Hood cells per pixel edge.");
  prm.leave_subsection();
}

// the isotropic scalar of a window: trace/dim of k (pressure, periodic) or of R = k^-1
// (velocity, where the ensemble averages the resistivity)
double iso(const std::vector<double>& A, int dim) {
  double t = 0.;
  for (int i = 0; i < dim; ++i) t += A[std::size_t(i * dim + i)];
  return t / dim;
}

// What the outputs need of a finished ensemble: the set-up and every window's values (buf:
// per window porosity, unbounded, dofs, then per BC k (dim^2), balance, seconds).
struct Solved {
  const std::string& type;
  int dim;
  double p, pixel, kappa_s;
  std::size_t d;
  const FlowOptions& fo;
  const std::vector<std::size_t>& deltas;
  const std::vector<FlowBoundaryCondition>& bcs;
  std::size_t Nw, per_window;
  bool plots;
  const std::vector<double>& buf;
};

// statistics per (bc, delta): the isotropic value of the window tensors; for velocity the
// ensemble mean of the resistivity R = k^-1 (the quantity whose average is bounded), shown
// as 1 / <R_iso> with the CI by the delta method ci(R) / R^2
struct Row {
  std::size_t windows = 0, unbounded = 0;
  double shown = NAN, ci95 = NAN, sd = NAN, porosity = 0., seconds = 0., balance = 0., dofs = 0.;
  std::vector<double> mean_tensor;
};

const double* window_values(const Solved& sv, std::size_t di, std::size_t r) {
  return sv.buf.data() + (di * sv.Nw + r) * sv.per_window;
}

Row row_stats(const Solved& sv, std::size_t b, std::size_t di) {
  const auto& bcs = sv.bcs;
  const int dim = sv.dim;
  const std::size_t Nw = sv.Nw, dd2 = std::size_t(dim * dim);
  auto at = [&](std::size_t d, std::size_t r) { return window_values(sv, d, r); };
  Row rw;
  const bool lower = bcs[b] == FlowBoundaryCondition::velocity;
  std::vector<double> x;
  rw.mean_tensor.assign(dd2, 0.);
  for (std::size_t r = 0; r < Nw; ++r) {
    const double* w = at(di, r);
    const double* o = w + 3 + b * (dd2 + 2);
    std::vector<double> k(o, o + dd2);
    const bool unb = w[1] != 0.;
    rw.unbounded += unb ? 1 : 0;
    std::vector<double> T = k;
    if (lower) T = unb ? std::vector<double>(dd2, 0.) : invert(k, dim);
    for (std::size_t e = 0; e < dd2; ++e) rw.mean_tensor[e] += T[e] / double(Nw);
    x.push_back(iso(T, dim));
    rw.porosity += w[0] / double(Nw);
    rw.seconds += o[dd2 + 1] / double(Nw);
    rw.balance = std::max(rw.balance, o[dd2]);
    rw.dofs = std::max(rw.dofs, w[2]);
  }
  rw.windows = Nw;
  const auto s = randomfields::summarize(x);
  if (lower) {
    rw.shown = 1. / s.mean;
    rw.ci95 = Nw > 1 ? s.ci95 / (s.mean * s.mean) : NAN;
    rw.sd = Nw > 1 ? s.sd : NAN; // of R_iso [1/m^2]
  } else {
    rw.shown = rw.unbounded ? INFINITY : s.mean;
    rw.ci95 = Nw > 1 && !rw.unbounded ? s.ci95 : NAN;
    rw.sd = Nw > 1 && !rw.unbounded ? s.sd : NAN;
  }
  return rw;
}

// table.csv's text, summary.json's result items and the rows per (bc, delta)
struct Tables {
  std::string csv;
  std::vector<std::string> items;
  std::vector<std::vector<Row>> rows;
};

Tables tables(const Solved& sv) {
  const auto& [deltas, bcs] = std::tie(sv.deltas, sv.bcs);
  const std::size_t nb = bcs.size();
  auto row = [&](std::size_t b, std::size_t di) { return row_stats(sv, b, di); };
  std::ostringstream csv;
  csv << "bc,delta,windows,unbounded_windows,k_iso_m2,ci95_m2,sd,mean_porosity,dofs,"
         "seconds_per_window,max_balance\n"
      << std::setprecision(10);
  std::vector<std::string> items;
  std::vector<std::vector<Row>> rows(nb);
  for (std::size_t b = 0; b < nb; ++b)
    for (std::size_t di = 0; di < deltas.size(); ++di) {
      const auto rw = row(b, di);
      rows[b].push_back(rw);
      csv << to_string(bcs[b]) << "," << deltas[di] << "," << rw.windows << "," << rw.unbounded
          << "," << rw.shown << "," << rw.ci95 << "," << rw.sd << "," << rw.porosity << ","
          << rw.dofs << "," << rw.seconds << "," << rw.balance << "\n";
      std::vector<std::string> mt;
      for (double v : rw.mean_tensor) mt.push_back(json_number(v));
      items.push_back(
          json_object({{"bc", json_string(to_string(bcs[b]))},
                       {"delta", std::to_string(deltas[di])},
                       {"windows", std::to_string(rw.windows)},
                       {"unbounded_windows", std::to_string(rw.unbounded)},
                       {"k_iso_m2", json_number(rw.shown)},
                       {"ci95_m2", json_number(rw.ci95)},
                       {"mean_tensor", json_array(mt)},
                       {"mean_tensor_is", json_string(bcs[b] == FlowBoundaryCondition::velocity
                                                          ? "resistivity <k^-1> [1/m^2]"
                                                          : "permeability <k> [m^2]")},
                       {"seconds_per_window", json_number(rw.seconds)},
                       {"max_balance", json_number(rw.balance)}}));
    }

  return {csv.str(), items, rows};
}

// every window (the scatter behind each mean)
void write_windows_h5(App& app, const Solved& sv) {
  const auto& [deltas, bcs] = std::tie(sv.deltas, sv.bcs);
  const int dim = sv.dim;
  const std::size_t Nw = sv.Nw, nb = bcs.size(), dd2 = std::size_t(dim * dim);
  auto at = [&](std::size_t di, std::size_t r) { return window_values(sv, di, r); };
  auto f = h5::File::create(app.output("windows.h5").string());
  const std::size_t total = deltas.size() * Nw;
  std::vector<double> por, unb;
  for (std::size_t di = 0; di < deltas.size(); ++di)
    for (std::size_t r = 0; r < Nw; ++r) {
      por.push_back(at(di, r)[0]);
      unb.push_back(at(di, r)[1]);
    }
  write_window_rows(f, deltas, std::vector<std::size_t>(deltas.size(), Nw));
  f.write("/porosity", por, {"1", "pore (fluid) volume fraction of each window"});
  const std::vector<std::uint8_t> unbounded(unb.begin(), unb.end());
  f.write("/unbounded", {unbounded.size()}, unbounded.data(),
          {"1", "1 where the window is all pore fluid (k = inf), else 0"});
  for (std::size_t b = 0; b < nb; ++b) {
    std::vector<double> k, bal, secs;
    for (std::size_t di = 0; di < deltas.size(); ++di)
      for (std::size_t r = 0; r < Nw; ++r) {
        const double* o = at(di, r) + 3 + b * (dd2 + 2);
        k.insert(k.end(), o, o + dd2);
        bal.push_back(o[dd2]);
        secs.push_back(o[dd2 + 1]);
      }
    const std::string g = "/" + to_string(bcs[b]) + "/";
    f.write(g + "k", {total, std::uint64_t(dim), std::uint64_t(dim)}, k.data(),
            {"m^2", "apparent permeability tensor of each window under " + to_string(bcs[b]) +
                        " boundary conditions (windows, dim, dim)"});
    f.write(g + "balance", bal,
            {"1", "max |<f.v> - D(v)| / max D over the loads of each window (energy "
                  "balance; 0 exactly)"});
    f.write(g + "seconds", secs, {"s", "wall time of each window's solves"});
  }
  f.attribute("/", "description",
              "Per-window apparent permeability tensors [m^2] of permeability_bounds: "
              "/<bc>/k has shape (windows, dim, dim); row i belongs to /delta[i], "
              "/realization[i], /porosity[i]; /unbounded[i] = 1 where the window is all pore "
              "fluid (k = inf).");
  f.attribute("/", "parameters", app.resolved_parameters());
  f.commit();
}

std::string summary_json(const Solved& sv, const Tables& t, int ranks) {
  const auto& items = t.items;
  return json_object({{"workflow", json_string("permeability_bounds")},
                      {"git_revision", json_string(git_revision())},
                      {"microstructure", json_string(sv.type)},
                      {"dim", std::to_string(sv.dim)},
                      {"solid_fraction", json_number(sv.p)},
                      {"grain_pixels", std::to_string(sv.d)},
                      {"pixel_size_m", json_number(sv.pixel)},
                      {"solid_permeability_m2", json_number(sv.kappa_s)},
                      {"ranks", std::to_string(ranks)},
                      {"results", json_array(items)}});
}

std::string report_md(const Solved& sv, const Tables& t, int ranks, bool figs) {
  const auto& [type, fo, deltas, bcs] = std::tie(sv.type, sv.fo, sv.deltas, sv.bcs);
  const int dim = sv.dim;
  const double p = sv.p, pixel = sv.pixel, kappa_s = sv.kappa_s;
  const std::size_t d = sv.d, Nw = sv.Nw, nb = bcs.size();
  const auto& rows = t.rows;
  // the hierarchy as the bounds require it: upper falling, lower rising with delta
  auto monotone = [&](std::size_t b, bool falling) {
    for (std::size_t di = 1; di < deltas.size(); ++di) {
      const double a = rows[b][di - 1].shown, c = rows[b][di].shown;
      if (!(falling ? c <= a : c >= a) && !std::isinf(a)) return false;
    }
    return true;
  };
  std::ostringstream md;
  md << std::setprecision(4);
  md << "# permeability_bounds: scale-dependent permeability bounds (paper Fig. 4b analog)\n\n"
     << "Microstructure `" << type << "`, " << dim << "D, solid fraction " << p
     << ", grain size d = " << d << " pixels of " << pixel << " m; solid permeability " << kappa_s
     << " m^2 (" << kappa_s / (pixel * pixel) << " pixel^2"
     << (kappa_s == 0. ? ", no-slip" : ", Brinkman") << "); Taylor-Hood Q2/Q1, "
     << fo.elements_per_pixel << " cell(s) per pixel edge; " << Nw << " windows per delta; "
     << ranks << " MPI rank(s) x " << omp_get_max_threads() << " thread(s); git " << git_revision()
     << ".\n\n"
     << "Boundary conditions (formulation and proofs of the orderings: "
        "`homogenization/include/periscale/homogenization/permeability.h`): **pressure** "
        "(linear pressure, no other constraint) gives <k^p_delta>, an upper bound falling "
        "with delta; **velocity** (uniform velocity on the boundary) gives <R^v_delta>^-1 with "
        "R = k^-1, a lower bound rising with delta; **periodic** lies between them per window "
        "and is not a bound. Values are isotropic: trace / dim of <k> (pressure, periodic) and "
        "1 / (trace / dim of <R>) (velocity). Windows that are all pore fluid have k = inf "
        "(counted).\n\n"
     << "The paper's Fig. 4b shows this hierarchy for a porous medium without numbers; there "
        "is nothing to compare value by value. Naive (arithmetic) averaging of the phase "
        "permeabilities is infinite here (the pores are Stokes fluid), so the naive-versus-"
        "ensemble comparison of the other studies has no finite counterpart.\n\n"
     << "| BC | delta | windows | all-fluid windows | k [m^2] | 95 % CI | mean porosity | DoFs "
        "| s / window | max balance |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t b = 0; b < nb; ++b)
    for (std::size_t di = 0; di < deltas.size(); ++di) {
      const auto& rw = rows[b][di];
      md << "| " << to_string(bcs[b]) << " | " << deltas[di] << " | " << rw.windows << " | "
         << rw.unbounded << " | " << rw.shown << " | " << rw.ci95 << " | " << rw.porosity << " | "
         << rw.dofs << " | " << rw.seconds << " | " << rw.balance << " |\n";
    }
  md << "\n";
  for (std::size_t b = 0; b < nb; ++b) {
    if (bcs[b] == FlowBoundaryCondition::periodic) continue;
    const bool up = bcs[b] == FlowBoundaryCondition::pressure;
    md << "- " << to_string(bcs[b]) << ": the ensemble means " << (up ? "fall" : "rise")
       << " with delta: " << (monotone(b, up) ? "yes" : "**no**") << " (means only; see the CIs)\n";
  }
  md << "\n"
     << (figs ? "![Permeability bounds against delta](hierarchy.png)\n\n" : "(no figures)\n\n")
     << "Files: `table.csv`, `summary.json` (mean tensors), `windows.h5` (every window's k), "
        "`parameters.prm`.\n";
  return md.str();
}

// table.csv, windows.h5, summary.json, the figures, report.md (rank 0)
void write_outputs(App& app, const Solved& sv, int ranks) {
  const Tables t = tables(sv);
  write_windows_h5(app, sv);
  h5::write_text_atomic(app.output("table.csv").string(), t.csv);
  h5::write_text_atomic(app.output("summary.json").string(), summary_json(sv, t, ranks) + "\n");
  const bool figs =
      sv.plots && run_plot_script("plot_permeability.py", {app.output_dir().string()});
  h5::write_text_atomic(app.output("report.md").string(), report_md(sv, t, ranks, figs));
  std::cerr << "[permeability_bounds] wrote " << app.output("report.md").string() << std::endl;
}

bool run(App& app, const WindowEnsemble& ensemble, const MpiSession& mpi) {
  const int rank = mpi.rank(), ranks = mpi.ranks();
  auto& prm = app.prm;
  prm.enter_subsection("microstructure");
  const std::string type = prm.get("type");
  const int dim = prm.get_integer("dim");
  const double p = prm.get_double("solid_fraction");
  const std::size_t d = std::size_t(prm.get_integer("grain_pixels"));
  const double pixel = prm.get_double("pixel_size");
  const std::string h5file = prm.get("hdf5_file"), h5set = prm.get("hdf5_dataset");
  prm.leave_subsection();
  require_in_range("microstructure/pixel_size", pixel, 1e-12, 1.);
  prm.enter_subsection("permeability");
  const double kappa_s = prm.get_double("solid_permeability");
  prm.leave_subsection();
  std::vector<std::size_t> deltas = ensemble.deltas;
  const std::size_t N = ensemble.realizations;
  const std::uint64_t seed = ensemble.seed;
  std::vector<FlowBoundaryCondition> bcs;
  for (const auto& s : ensemble.boundary_conditions)
    bcs.push_back(flow_boundary_condition_names.parse(s, "study/boundary_conditions"));
  FlowOptions fo;
  fo.phase_permeability = {INFINITY, kappa_s};
  prm.enter_subsection("window");
  fo.elements_per_pixel = prm.get_integer("elements_per_pixel");
  prm.leave_subsection();
  const bool plots = ensemble.plots;
  const bool wants_velocity =
      std::find(bcs.begin(), bcs.end(), FlowBoundaryCondition::velocity) != bcs.end();
  if (wants_velocity && kappa_s == 0.)
    throw InvalidParameter("permeability/solid_permeability", "0",
                           "> 0 m^2 when study/boundary_conditions has velocity",
                           "a uniform boundary velocity meets a no-slip solid with a jump "
                           "(unbounded dissipation)");
  Phase fluid, solid;
  fluid.name = "pore";
  solid.name = "solid";
  if (type == "hdf5") {
    if (h5file.empty()) throw InvalidParameter("microstructure/hdf5_file", "", "a file");
    deltas = {1};
  }
  const std::size_t max_delta = *std::max_element(deltas.begin(), deltas.end());
  auto make = [&](std::size_t delta, std::uint64_t r) -> Microstructure {
    const std::uint64_t s = randomfields::stream_key(seed, delta, r);
    Microstructure m;
    // Windows must be samples of one stationary medium (the hierarchy compares windows of
    // different sizes from the same medium): disks come from a periodic RSA (uniform centre
    // density) in a box one grain larger all round, so they straddle the window's edges as
    // in the bulk, and the field is thresholded at the normal quantile, so the window's
    // porosity fluctuates freely.
    // one box size for every delta (that of the largest window plus the margin), so every
    // window comes from the same medium
    const std::size_t n = delta * d, big = (max_delta + 2) * d, off = (big - n) / 2;
    if (type == "hdf5")
      m = read_microstructure_h5(h5file, h5set, {fluid, solid}, pixel);
    else if (type == "inclusions")
      m = random_inclusions(dim, big, 0.5 * double(d), p, fluid, solid, s, true)
              .window({off, off, off}, {n, n, n});
    else
      m = thresholded_gaussian(dim, big, double(d), p, fluid, solid, s, false)
              .window({off, off, off}, {n, n, n});
    m.pixel_size = pixel;
    return m;
  };
  // the first window checks the whole set-up before the ensemble starts
  solve_permeability_window(make(deltas[0], 0), fo, bcs);
  const std::size_t Nw = type == "hdf5" ? 1 : N;
  const std::size_t nb = bcs.size(), dd2 = std::size_t(dim * dim);
  // per window: porosity, unbounded, dofs, then per BC: k (dim^2), balance, seconds
  const std::size_t per_window = 3 + nb * (dd2 + 2);
  const auto jobs = WindowEnsemble{deltas, N, seed, {}, plots}.jobs(Nw); // (delta, realization)
  const auto buf = run_spread(jobs.size(), per_window, "windows", [&](std::size_t j, double* out) {
    const auto m = make(deltas[jobs[j].first], jobs[j].second);
    const auto w = solve_permeability_window(m, fo, bcs);
    out[0] = w.porosity;
    out[1] = w.unbounded ? 1. : 0.;
    out[2] = double(w.dofs);
    for (std::size_t b = 0; b < nb; ++b) {
      const auto& t = w.tensors[b];
      double* o = out + 3 + b * (dd2 + 2);
      std::copy(t.k.begin(), t.k.end(), o);
      o[dd2] = t.balance;
      o[dd2 + 1] = t.seconds;
    }
  });
  if (rank != 0) return false;
  write_outputs(app, {type, dim, p, pixel, kappa_s, d, fo, deltas, bcs, Nw, per_window, plots, buf},
                ranks);
  return true;
}

} // namespace

int main(int argc, char** argv) {
  WindowStudyDefinition def;
  def.name = "permeability_bounds";
  def.description = "scale-dependent bounds on the permeability of random porous windows "
                    "(Stokes-Brinkman, paper Fig. 4b)";
  def.ensemble.boundary_conditions = "pressure, periodic, velocity";
  def.ensemble.boundary_conditions_allowed = flow_boundary_condition_names.allowed();
  def.ensemble.boundary_conditions_doc =
      "pressure: no boundary condition besides the linear pressure (upper bound); velocity: "
      "uniform velocity on the boundary (lower bound); periodic: periodic velocity and pressure "
      "(between the two, not a bound).";
  def.declare = declare;
  def.run = run;
  return run_window_study(argc, argv, def);
}

// Workflow pipeline (the main job): random microstructure of the column -> mesoscale windows
// of size L around the peridynamic nodes solved under d and t (homogenization, deal.II) ->
// bound fields K^d(x), G^d(x), K^t(x), G^t(x) and the exact window density rho(x) on the lattice
// -> Monte Carlo impact ensembles for the d and the t fields (Strategy 1 over microstructure
// realizations) against naive averaging (homogeneous Voigt and Reuss averages of the phases' K
// and G with the mean density, Strategy 2). A list of window sizes L sweeps the mesoscale.
//
// Windows: 3D elastic windows tile the column; a window is `window size / lattice spacing`
// lattice cells per edge (1: each node's own cell), and every node inside takes its window's
// values (piecewise-constant interpolation). K^d = (1/9) sum C^d_iijj, K^t = 1 / sum S^t_iijj
// (pure dilatation / pure pressure); G^d, G^t the isotropic projections of C^d and S^t
// (homogenization/bounds.h). Bond-based models (Poisson 1/4) use K only; the state-based model
// (solver/bond_model = lps) uses K and G. Y and s0 stay those of Table 1 granite.
// Stage 1 is cached per (microstructure seed, parameters): fields/*.h5 are reused when the
// impact stage is rerun alone.
#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/homogenization/bound_fields.h"
#include "periscale/homogenization/bounds.h"
#include "periscale/randomfields/rng.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/study.h"

#include <mpi.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <numeric>
#include <sstream>

using namespace periscale;
using namespace periscale::homogenization;
using namespace periscale::peridynamics;
using namespace periscale::workflows;
namespace P = dealii::Patterns;
namespace fs = std::filesystem;

namespace {

struct PipelineState {
  std::string out, signature;
  std::vector<double> sizes; // window sizes L [m]
  std::size_t realizations = 0;
  double grain = 0., voxel = 0., spacing = 0.;
  std::vector<Phase> phases;
  std::vector<double> fractions;
  double window_seconds = 0.;
  std::size_t windows = 0;
  std::array<std::size_t, 3> column_nodes{};
  // what the window stage's computation needs of the checked parameters
  std::size_t voxels_per_grain = 0;
  std::uint64_t microstructure_seed = 0;
  double compliant_fraction = 0.;
  std::vector<double> mineral_fractions; // as given (the four minerals, sum 1)
  std::array<std::size_t, 3> column_voxels{};
  std::string signature_prefix, resolved;
};

void declare(dealii::ParameterHandler& prm) {
  prm.enter_subsection("microstructure");
  prm.declare_entry("grain_size", "1e-3", P::Double(0.),
                    "Grain size d [m] of the granite-like random checkerboard (cubic grains).");
  prm.declare_entry("voxels_per_grain", "2", P::Integer(1, 16),
                    "Voxels (Q1 elements) per grain edge.");
  prm.declare_entry("volume_fractions", "0.30, 0.35, 0.30, 0.05", P::List(P::Double(0., 1.), 4, 4),
                    "Volume fractions of quartz, plagioclase, K-feldspar, biotite (sum 1; "
                    "moduli and densities: approximate handbook values, Mavko et al.).");
  prm.declare_entry("seed", "1957", P::Integer(0), "Microstructure r is drawn from (seed, r).");
  prm.declare_entry(
      "compliant_fraction", "0.2", P::Double(0., 0.5),
      "Volume fraction of voxels that become the compliant phase (microcracks smeared over "
      "voxels), each voxel independently, drawn from (seed, r). Real granite is softer than "
      "its minerals because of microcracks; the default (with the compliant moduli) makes "
      "the window bounds bracket Table 1's K and the G of the measured 5.33 km/s (README, "
      "'pipeline'). 0: the minerals alone.");
  prm.declare_entry("compliant_bulk_modulus", "1e9", P::Double(0.),
                    "K [Pa] of the compliant phase (> 0). Dry cracks are compliant in "
                    "dilatation far more than in shear.");
  prm.declare_entry("compliant_shear_modulus", "16.5e9", P::Double(0.),
                    "G [Pa] of the compliant phase (> 0).");
  prm.declare_entry("compliant_density", "2636", P::Double(0.),
                    "Density [kg/m^3] of the compliant phase (default: the minerals' mean, so "
                    "that a smeared crack adds no porosity).");
  prm.leave_subsection();
  prm.enter_subsection("window");
  prm.declare_entry("sizes", "2e-3", P::List(P::Double(0.), 1),
                    "Window edge L [m] (delta = L / d); a list sweeps the mesoscale. Each must be "
                    "a whole number of lattice spacings and at least one grain.");
  prm.leave_subsection();
}

std::string rtag(std::size_t r) { // realization tag, as PropertyFieldSpec::file_of writes it
  char b[32];
  std::snprintf(b, sizeof b, "r%05zu", r);
  return b;
}

std::string mm(double L) {
  std::ostringstream o;
  o << L * 1e3 << "mm";
  return o.str();
}

// The window stage's parameters (the study's `prepare` stage, before the plan is checked): the
// microstructure and window parameters checked, nothing computed, so a bad study entry is
// refused before the windows run.
void window_parameters(const StudyContext& ctx, PipelineState& state) {
  dealii::ParameterHandler& prm = *ctx.prm;
  const ImpactSetup& base = *ctx.base;
  state.out = ctx.output_dir;
  prm.enter_subsection("microstructure");
  const double d = prm.get_double("grain_size");
  const std::size_t vpg = std::size_t(prm.get_integer("voxels_per_grain"));
  const auto fr = parse_double_list(prm.get("volume_fractions"));
  const std::uint64_t mseed = std::uint64_t(prm.get_integer("seed"));
  const double pc = prm.get_double("compliant_fraction");
  Phase compliant;
  compliant.name = "compliant";
  compliant.bulk_modulus = compliant.conductivity = prm.get_double("compliant_bulk_modulus");
  compliant.shear_modulus = prm.get_double("compliant_shear_modulus");
  compliant.density = prm.get_double("compliant_density");
  prm.leave_subsection();
  require_in_range("microstructure/compliant_bulk_modulus", compliant.bulk_modulus, 0., 1e13, true);
  require_in_range("microstructure/compliant_shear_modulus", compliant.shear_modulus, 0., 1e13,
                   true);
  require_in_range("microstructure/compliant_density", compliant.density, 0., 1e5, true);
  prm.enter_subsection("window");
  const auto sizes = parse_double_list(prm.get("sizes"));
  prm.leave_subsection();
  std::string resolved;
  {
    std::ostringstream os;
    prm.print_parameters(os, dealii::ParameterHandler::ShortPRM);
    resolved = os.str();
  }
  require_distinct("window/sizes", sizes);
  prm.enter_subsection("study");
  const std::size_t N = std::size_t(prm.get_integer("realizations"));
  prm.leave_subsection();
  const auto& col = base.problem.bodies.at(base.problem.target_body);
  const double h = base.problem.options.spacing, voxel = d / double(vpg);
  require_in_range("microstructure/grain_size", d, 0., 0.02, true);
  std::array<std::size_t, 3> nodes{}, vox{};
  for (int a = 0; a < 3; ++a) {
    nodes[a] = std::size_t(std::lround(col.size[a] / h));
    const double nv = col.size[a] / voxel;
    if (std::abs(nv - std::round(nv)) > 1e-6)
      throw InvalidParameter(
          "microstructure/grain_size", std::to_string(d),
          "a grain grid that fits the column (column edge / voxel size integer)");
    vox[a] = std::size_t(std::lround(nv));
  }
  for (double L : sizes) {
    if (L < d * (1 - 1e-9))
      throw InvalidParameter("window/sizes", std::to_string(L),
                             ">= the grain size " + std::to_string(d) +
                                 " m (L smaller than a grain)");
    const double cells = L / h, wv = L / voxel;
    if (std::abs(cells - std::round(cells)) > 1e-6 || std::abs(wv - std::round(wv)) > 1e-6)
      throw InvalidParameter("window/sizes", std::to_string(L),
                             "a whole number of lattice spacings (" + std::to_string(h) +
                                 " m) and of voxels (" + std::to_string(voxel) + " m)");
    for (int a = 0; a < 3; ++a)
      if (nodes[a] % std::size_t(std::lround(cells)) != 0)
        throw InvalidParameter("window/sizes", std::to_string(L),
                               "a divisor of the column's node count per axis (windows must "
                               "tile the lattice)");
  }
  state.sizes = sizes;
  state.realizations = N;
  state.grain = d;
  state.voxel = voxel;
  state.spacing = h;
  state.phases = granite_minerals();
  state.fractions = fr;
  // the compliant phase is phase 4; nominal fractions: minerals scaled by 1 - pc
  state.phases.push_back(compliant);
  for (double& x : state.fractions) x *= 1. - pc;
  state.fractions.push_back(pc);
  state.column_nodes = nodes;
  std::ostringstream sig;
  sig << std::setprecision(17) << "KGrho " << d << " " << vpg << " " << mseed << " " << h;
  for (double x : fr) sig << " " << x;
  sig << " compliant " << pc << " " << compliant.bulk_modulus << " " << compliant.shear_modulus
      << " " << compliant.density;
  for (int a = 0; a < 3; ++a) sig << " " << col.size[a];
  state.voxels_per_grain = vpg;
  state.microstructure_seed = mseed;
  state.compliant_fraction = pc;
  state.mineral_fractions = fr;
  state.column_voxels = vox;
  state.signature_prefix = sig.str();
  state.resolved = resolved;
}

// The window stage's computation (the study's `prepare_fields` stage, after the whole plan is
// checked): the bound fields of every rank's realizations (r % ranks), then a barrier: the
// impact jobs of any rank may need any realization's fields.
void window_fields(const StudyContext& ctx, PipelineState& state) {
  const int rank = ctx.rank, ranks = ctx.ranks;
  const std::size_t N = state.realizations, vpg = state.voxels_per_grain;
  const std::uint64_t mseed = state.microstructure_seed;
  const double pc = state.compliant_fraction, voxel = state.voxel, h = state.spacing,
               d = state.grain;
  const std::vector<double>& fr = state.mineral_fractions;
  const std::vector<double>& sizes = state.sizes;
  const auto& vox = state.column_voxels;
  const auto& nodes = state.column_nodes;
  const std::string& resolved = state.resolved;
  std::ostringstream sig;
  sig << state.signature_prefix;
  if (rank == 0)
    std::cerr << "[pipeline] window stage: " << N << " microstructure(s) x " << sizes.size()
              << " window size(s) over " << ranks << " rank(s)" << std::endl;
  const auto t0 = std::chrono::steady_clock::now();
  WindowOptions wo;
  wo.physics = Physics::elasticity;
  fs::create_directories(fs::path(state.out) / "fields");
  for (std::size_t r = 0; r < N; ++r) {
    if (int(r % std::size_t(ranks)) != rank) continue;
    Microstructure m;
    bool made = false;
    for (double L : sizes) {
      std::ostringstream s;
      s << sig.str() << " L " << L << " r " << r << " " << git_revision();
      const std::string signature = std::to_string(fnv(s.str()));
      const std::string file =
          (fs::path(state.out) / "fields" / ("L" + mm(L) + "_" + rtag(r) + ".h5")).string();
      if (fs::exists(file)) {
        try {
          if (h5::File::open_read(file).string_attribute("/", "signature") == signature) continue;
        } catch (const std::exception&) {
        }
      }
      if (!made) {
        m = random_multiphase_checkerboard(
            3, {vox[0] / vpg, vox[1] / vpg, vox[2] / vpg}, vpg, fr,
            std::vector<Phase>(state.phases.begin(), state.phases.begin() + 4),
            randomfields::stream_key(mseed, 0x4d494352ull, r));
        m.pixel_size = voxel;
        m.phases = state.phases; // + the compliant phase (id 4)
        if (pc > 0.) {
          randomfields::Xoshiro256pp rng(
              randomfields::stream_key(mseed, 0x43524b53ull /*CRKS*/, r));
          for (auto& ph : m.phase)
            if (rng.uniform_open() < pc) ph = 4;
        }
        made = true;
      }
      const std::size_t W = std::size_t(std::lround(L / voxel));
      const auto bf = bound_fields(m, W, W, wo, {BoundaryCondition::d, BoundaryCondition::t});
      write_bound_fields((fs::path(state.out) / "fields" /
                          ("bound_fields_L" + mm(L) + "_r" + std::to_string(r) + ".h5"))
                             .string(),
                         bf, signature);
      // node fields: each node takes the values of the window that contains it
      const std::size_t c = std::size_t(std::lround(L / h));
      std::vector<double> Kd(nodes[0] * nodes[1] * nodes[2]), Kt(Kd.size()), rho(Kd.size()),
          Gd(Kd.size()), Gt(Kd.size());
      for (std::size_t i = 0; i < nodes[0]; ++i)
        for (std::size_t j = 0; j < nodes[1]; ++j)
          for (std::size_t k = 0; k < nodes[2]; ++k) {
            const std::size_t w = ((i / c) * bf.n[1] + j / c) * bf.n[2] + k / c;
            const std::size_t n = (i * nodes[1] + j) * nodes[2] + k;
            Kd[n] = bf.K_d[w];
            Kt[n] = bf.K_t[w];
            Gd[n] = bf.G_d[w];
            Gt[n] = bf.G_t[w];
            rho[n] = bf.density[w];
          }
      auto f = h5::File::create(file);
      const std::vector<std::uint64_t> shape{nodes[0], nodes[1], nodes[2]};
      const std::string per_node = " of the window holding each PD node of the column, axes "
                                   "(i, j, k) of the node lattice (spacing_m apart)";
      f.write("/bulk_modulus_d", shape, Kd.data(),
              {"Pa", "apparent bulk modulus K^d (displacement conditions)" + per_node});
      f.write("/bulk_modulus_t", shape, Kt.data(),
              {"Pa", "apparent bulk modulus K^t (traction conditions)" + per_node});
      f.write("/shear_modulus_d", shape, Gd.data(),
              {"Pa", "apparent shear modulus G^d (displacement conditions)" + per_node});
      f.write("/shear_modulus_t", shape, Gt.data(),
              {"Pa", "apparent shear modulus G^t (traction conditions)" + per_node});
      f.write("/density", shape, rho.data(), {"kg/m^3", "mean density" + per_node});
      // a slice of the microstructure (phase ids, mid-plane z) for the report's figure
      std::vector<std::int32_t> slice;
      for (std::size_t i = 0; i < m.n[0]; ++i)
        for (std::size_t j = 0; j < m.n[1]; ++j)
          slice.push_back(m.phase[m.index(i, j, m.n[2] / 2)]);
      f.write("/microstructure_midplane_phase", {m.n[0], m.n[1]}, slice.data(),
              {"1", "phase id of each voxel of the microstructure's mid-plane z slice, axes "
                    "(i, j) of the voxels (voxel_size_m apart): 0 quartz, 1 plagioclase, "
                    "2 K-feldspar, 3 biotite, 4 compliant"});
      f.attribute("/microstructure_midplane_phase", "phase_names",
                  std::string("quartz,plagioclase,K-feldspar,biotite,compliant"));
      f.attribute("/", "spacing_m", h);
      f.attribute("/", "voxel_size_m", voxel);
      f.attribute("/", "signature", signature);
      f.attribute("/", "window_seconds", bf.seconds);
      f.attribute("/", "windows", std::int64_t(bf.size()));
      f.attribute("/", "delta", L / d);
      // what made it: the resolved parameters, the microstructure seed and stream, the revision
      f.attribute("/", "parameters", resolved);
      f.attribute("/", "git_revision", std::string(git_revision()));
      f.attribute("/", "seed", std::int64_t(mseed));
      f.attribute("/", "realization", std::int64_t(r));
      f.commit();
      std::cerr << "[pipeline] rank " << rank << ": microstructure r" << r << ", L = " << mm(L)
                << ": " << bf.size() << " windows in " << bf.seconds << " s" << std::endl;
    }
  }
  MPI_Barrier(MPI_COMM_WORLD);
  state.window_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The impact cases: the d and t bound fields of every window size, and the naive Voigt and
// Reuss averages of the phases (from the window stage's state).
std::vector<StudyCase> pipeline_cases(const PipelineState& state) {
  const double d = state.grain;
  double Kv = 0., Kr = 0., Gv = 0., Gr = 0., rho = 0.;
  const auto& fq = state.fractions; // nominal, compliant phase included
  for (std::size_t q = 0; q < fq.size(); ++q) {
    Kv += fq[q] * state.phases[q].bulk_modulus;
    Kr += fq[q] / state.phases[q].bulk_modulus;
    Gv += fq[q] * state.phases[q].shear_modulus;
    Gr += fq[q] / state.phases[q].shear_modulus;
    rho += fq[q] * state.phases[q].density;
  }
  Kr = 1. / Kr;
  Gr = 1. / Gr;
  auto constant = [](NodeProperty p, double v) {
    PropertyFieldSpec f;
    f.property = p;
    f.marginal = randomfields::Marginal::gaussian(v, 0.);
    return f;
  };
  auto from_file = [&](NodeProperty p, double L, const std::string& set) {
    PropertyFieldSpec f;
    f.property = p;
    f.hdf5_file = (fs::path(state.out) / "fields" / ("L" + mm(L) + "_{r}.h5")).string();
    f.hdf5_dataset = set;
    return f;
  };
  std::vector<StudyCase> out;
  for (double L : state.sizes) {
    for (const char* b : {"d", "t"}) {
      StudyCase c;
      c.name = std::string("bound_K") + b + "_L" + mm(L);
      c.label = std::string("K^") + b + ", G^" + b + " fields, L = " + mm(L) + " (delta " +
                fmt(L / d, 3) + ")";
      // G after K: it replaces the G that a K field scales at fixed Poisson ratio
      c.heterogeneity.fields = {
          from_file(NodeProperty::bulk_modulus, L, std::string("/bulk_modulus_") + b),
          from_file(NodeProperty::shear_modulus, L, std::string("/shear_modulus_") + b),
          from_file(NodeProperty::density, L, "/density")};
      out.push_back(c);
    }
  }
  StudyCase v{"naive_voigt", "naive: Voigt <K>, <G>, <rho>", {}, std::nullopt, "", "", "", "", {}};
  v.heterogeneity.fields = {constant(NodeProperty::bulk_modulus, Kv),
                            constant(NodeProperty::shear_modulus, Gv),
                            constant(NodeProperty::density, rho)};
  StudyCase re{"naive_reuss", "naive: Reuss K, G, <rho>", {}, std::nullopt, "", "", "", "", {}};
  re.heterogeneity.fields = {constant(NodeProperty::bulk_modulus, Kr),
                             constant(NodeProperty::shear_modulus, Gr),
                             constant(NodeProperty::density, rho)};
  out.push_back(v);
  out.push_back(re);
  return out;
}

std::string extra_report(const StudyContext& ctx, const std::vector<StudyRow>& rows,
                         const PipelineState& state) {
  const std::string& out = ctx.output_dir;
  const bool plots = ctx.plots;
  std::ostringstream md;
  md << "## Window stage (homogenization)\n\n"
     << "Granite-like random checkerboard of quartz / plagioclase / K-feldspar / biotite, "
        "plus compliant voxels (fractions";
  for (double x : state.fractions) md << " " << x;
  md << "), grain " << state.grain * 1e3 << " mm, voxel " << state.voxel * 1e3
     << " mm; 3D elastic windows under d and t tiling the column; " << state.realizations
     << " microstructure realizations; stage wall time " << fmt(state.window_seconds, 3)
     << " s (cached files are reused).\n\n"
     << "| L | delta | K^d mean ± SD [GPa] | K^t mean ± SD [GPa] | G^d mean ± SD [GPa] | G^t "
        "mean ± SD [GPa] | K^t <= K^d and G^t <= G^d at every node | "
        "rho mean ± SD [kg/m^3] | windows per realization | s per window |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n";
  for (double L : state.sizes) {
    std::vector<double> kd, kt, gd, gt, rho;
    double secs = 0.;
    std::int64_t windows = 0;
    bool ordered = true;
    for (std::size_t r = 0; r < state.realizations; ++r) {
      const auto f = h5::File::open_read(out + "/fields/L" + mm(L) + "_" + rtag(r) + ".h5");
      const auto a = f.read_doubles("/bulk_modulus_d"), t = f.read_doubles("/bulk_modulus_t"),
                 p = f.read_doubles("/density"), ga = f.read_doubles("/shear_modulus_d"),
                 gb = f.read_doubles("/shear_modulus_t");
      for (std::size_t i = 0; i < a.size(); ++i)
        ordered = ordered && t[i] <= a[i] * (1 + 1e-12) && gb[i] <= ga[i] * (1 + 1e-12);
      kd.insert(kd.end(), a.begin(), a.end());
      kt.insert(kt.end(), t.begin(), t.end());
      gd.insert(gd.end(), ga.begin(), ga.end());
      gt.insert(gt.end(), gb.begin(), gb.end());
      rho.insert(rho.end(), p.begin(), p.end());
      secs += f.double_attribute("/", "window_seconds");
      windows = std::int64_t(f.double_attribute("/", "windows"));
    }
    auto ms = [](const std::vector<double>& v, double scale) {
      const double m = std::accumulate(v.begin(), v.end(), 0.) / double(v.size());
      double s = 0.;
      for (double x : v) s += (x - m) * (x - m);
      return fmt(m * scale, 4) + " ± " + fmt(std::sqrt(s / double(v.size() - 1)) * scale, 3);
    };
    md << "| " << mm(L) << " | " << fmt(L / state.grain, 3) << " | " << ms(kd, 1e-9) << " | "
       << ms(kt, 1e-9) << " | " << ms(gd, 1e-9) << " | " << ms(gt, 1e-9) << " | "
       << (ordered ? "yes" : "NO") << " | " << ms(rho, 1.) << " | " << windows << " | "
       << fmt(secs / double(std::max<std::int64_t>(1, windows * std::int64_t(state.realizations))),
              3)
       << " (1 thread each) |\n";
  }
  double Kv = 0., Kr = 0., Gv = 0., Gr = 0.;
  for (std::size_t q = 0; q < state.fractions.size(); ++q) {
    Kv += state.fractions[q] * state.phases[q].bulk_modulus;
    Kr += state.fractions[q] / state.phases[q].bulk_modulus;
    Gv += state.fractions[q] * state.phases[q].shear_modulus;
    Gr += state.fractions[q] / state.phases[q].shear_modulus;
  }
  const Material table1 = Material::westerly_granite();
  md << "\nPhase averages: Voigt K " << fmt(Kv * 1e-9, 4) << " GPa, Reuss K " << fmt(1e-9 / Kr, 4)
     << " GPa; Voigt G " << fmt(Gv * 1e-9, 4) << " GPa, Reuss G " << fmt(1e-9 / Gr, 4)
     << " GPa (Table 1 granite: K " << fmt(table1.bulk_modulus * 1e-9, 4)
     << " GPa; G from the measured 5.33 km/s: " << fmt(table1.shear_modulus * 1e-9, 4)
     << " GPa). Averages over the nominal fractions, the compliant phase included; the minerals "
        "alone are stiffer than Table 1's rock. G enters the impact runs only with "
        "solver/bond_model = lps.\n\n";
  // Do the bound fields bracket the response? The gathered ensemble-mean wave speeds.
  std::map<std::pair<std::string, std::string>, std::pair<double, double>> w; // mean, ci
  for (const auto& r : rows) {
    std::ostringstream v;
    v << std::setprecision(8) << r.impact_speed;
    w[{r.case_name, v.str()}] = {r.wave_speed_mean, r.wave_speed_ci95};
  }
  // the study table has no naive run for the bound-field cases (their naive counterparts are the
  // Voigt and Reuss cases), so the ensemble - naive differences are given here: K^t against
  // Reuss, K^d against Voigt, with the ensemble's 95 % half-width
  // (no rows: a study on a problem file, whose measures are the specimen's, not wave speeds)
  if (!rows.empty())
    md << "| L | impact speed [m/s] | wave speed, t fields (K^t, G^t) | d fields (K^d, G^d) | "
          "naive Reuss | naive Voigt | t − Reuss | d − Voigt | Reuss <= t <= d <= Voigt |\n"
          "|---|---|---|---|---|---|---|---|---|\n";
  for (double L : state.sizes)
    for (const auto& [key, val] : w) {
      if (key.first != "bound_Kd_L" + mm(L)) continue;
      const auto& v = key.second;
      const auto kd = val, kt = w[{"bound_Kt_L" + mm(L), v}], vo = w[{"naive_voigt", v}],
                 re = w[{"naive_reuss", v}];
      const bool br = re.first <= kt.first && kt.first <= kd.first && kd.first <= vo.first;
      md << "| " << mm(L) << " | " << v << " | " << fmt(kt.first) << " ± " << fmt(kt.second, 3)
         << " | " << fmt(kd.first) << " ± " << fmt(kd.second, 3) << " | " << fmt(re.first) << " | "
         << fmt(vo.first) << " | " << fmt(kt.first - re.first) << " ± " << fmt(kt.second, 3)
         << " | " << fmt(kd.first - vo.first) << " ± " << fmt(kd.second, 3) << " | "
         << (br ? "yes" : "no") << " |\n";
    }
  md << "\n";
  if (plots && run_plot_script("plot_pipeline.py", {out}))
    md << "![Microstructure slice, K^d, K^t, rho on the mid-plane; "
          "histograms](pipeline_fields.png)\n\n";
  return md.str();
}

} // namespace

int main(int argc, char** argv) {
  PipelineState state; // window stage -> cases -> report
  StudyDefinition def;
  def.name = "pipeline";
  def.description = "microstructure -> bound fields K^d, G^d, K^t, G^t, rho -> impact ensembles "
                    "vs naive averaging";
  def.default_speeds = "100";
  def.default_end_times = "100e-6";
  def.default_field_fractions = "0.5, 1";
  def.default_realizations = 3;
  def.naive_by_default = false;
  def.declare = declare;
  def.prepare = [&](const StudyContext& ctx) { window_parameters(ctx, state); };
  def.prepare_fields = [&](const StudyContext& ctx) { window_fields(ctx, state); };
  def.cases = [&](dealii::ParameterHandler&, const ImpactSetup&) { return pipeline_cases(state); };
  def.extra_report = [&](const StudyContext& ctx, const std::vector<StudyRow>& rows) {
    return extra_report(ctx, rows, state);
  };
  return run_study(argc, argv, def);
}

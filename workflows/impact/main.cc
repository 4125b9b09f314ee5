// Workflow impact (paper Secs. 5-6, Figs. 8-10, homogeneous rows of Tables 2-5): a steel block
// hits a granite column; bond-based peridynamics with contact; tracers on the column's centre
// line give the wave speed the way the paper measures it; the Hugoniot of eq. (34) gives the
// shock speed to compare with; fragments tell whether the rear face spalls.
//
// Recipe:
//   1. read and validate parameters (nothing runs on invalid input);
//   2. build the two bodies on their lattices, compute the stable time step;
//   3. resume from the checkpoint if one matches these parameters;
//   4. step to the end time: tracers every step, snapshots at the output times, checkpoints;
//   5. measure: wave speed fit, impedance match and Hugoniot, fragments/spall, energy, momentum;
//   6. write HDF5+XDMF snapshots, CSV tables, figures, summary.json, report.md.
#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"
#include "periscale/core/hdf5_parallel.h"
#include "periscale/core/xdmf.h"
#include "periscale/peridynamics/measurements.h"
#include "periscale/peridynamics/system.h"
#include "periscale/workflows/app.h"
#include "periscale/workflows/csv.h"
#include "periscale/workflows/impact_parameters.h"
#include "periscale/workflows/mpi_session.h"
#include "periscale/workflows/study.h"

#include <deal.II/base/utilities.h>

#include <omp.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <span>
#include <sstream>

using namespace periscale;
using namespace periscale::peridynamics;
using namespace periscale::workflows;
namespace P = dealii::Patterns;
using dealii::ParameterHandler;

namespace {

void declare(ParameterHandler& prm) {
  declare_impact_problem(prm);
  prm.enter_subsection("output");
  prm.declare_entry(
      "times", "1e-6, 25e-6, 50e-6, 100e-6, 250e-6", P::List(P::Double(0.), 0),
      "Snapshot times [s] (paper: 1, 25, 50, 100, 250, 1876 us at 100 m/s; "
      "about 15 us at 4000 m/s). Times past solver/end_time: the default ones are dropped "
      "with a note; one you set is an error (that snapshot would never be written).");
  prm.declare_entry("plots", "true", P::Bool(), "PNG figures (python3-matplotlib).");
  prm.declare_entry("energy_interval", "50", P::Integer(1),
                    "Steps between samples of the global checks (energies, momentum) in "
                    "energy.csv.");
  prm.declare_entry("checkpoint_interval", "500", P::Integer(0),
                    "Steps between checkpoints (0: none). Rerunning the same command resumes "
                    "from the last one.");
  prm.leave_subsection();
  prm.enter_subsection("debug");
  prm.declare_entry("sigkill_after_step", "0", P::Integer(0),
                    "Testing only: send SIGKILL to this process after this step (0: never), "
                    "unless the run resumed from a checkpoint.");
  prm.leave_subsection();
}

struct Setup : ImpactSetup {
  std::vector<double> output_times;
  bool plots = true;
  std::size_t checkpoint_interval = 0, kill_after = 0, energy_interval = 50;
};

Setup parse(ParameterHandler& prm) {
  Setup s;
  static_cast<ImpactSetup&>(s) = parse_impact_problem(prm);
  prm.enter_subsection("output");
  s.output_times = parse_double_list(prm.get("times"));
  s.plots = prm.get_bool("plots");
  s.checkpoint_interval = prm.get_integer("checkpoint_interval");
  s.energy_interval = prm.get_integer("energy_interval");
  prm.leave_subsection();
  prm.enter_subsection("debug");
  s.kill_after = prm.get_integer("sigkill_after_step");
  prm.leave_subsection();
  return s;
}

std::string snapshot_name(std::size_t index) {
  std::ostringstream name;
  name << "snapshot_" << std::setw(3) << std::setfill('0') << index << ".h5";
  return name.str();
}

void snapshot_attributes(const App& app, const System& s, h5::File& f) {
  f.attribute("/", "time_s", s.time());
  f.attribute("/", "step", static_cast<std::int64_t>(s.steps_done()));
  f.attribute("/", "parameters", app.resolved_parameters());
  f.attribute("/", "git_revision", std::string(git_revision()));
  f.attribute("/", "spacing_m", s.options().spacing);
}

// Snapshot at one output time (positions, velocity and displacement vectors, reference
// position, speed, damage, volume, body id; ParaView Polyvertex with one cell per node): every
// rank writes the columns (rows of /position) of the nodes it owns with parallel HDF5, exact
// there without any gather (no rank holds every node's snapshot); then rank 0 adds the
// attributes and renames the file into place. One rank writes the same way over
// MPI_COMM_SELF, so the files are the same for any rank count (check_impact_ranks.cmake
// compares them).
void write_snapshot(const App& app, const System& s, std::size_t index) {
  const std::uint64_t N = s.size();
  const auto own = s.owned_nodes();
  const std::uint64_t b = own[0], n = own[1] - own[0];
  const auto damage = s.owned_damage();
  std::vector<double> xyz(3 * n), column(n);
  std::vector<std::int32_t> body(n);
  const std::string path = app.output(snapshot_name(index)).string();
  h5::write_collectively(
      path, s.ranks() > 1 ? s.communicator() : MPI_COMM_SELF,
      [&](h5::CollectiveFile& f) {
        for (std::size_t q = 0; q < n; ++q) {
          const auto x = s.position(b + q);
          xyz[3 * q] = x[0], xyz[3 * q + 1] = x[1], xyz[3 * q + 2] = x[2];
        }
        f.write_rows("/position", N, 3, b, n, xyz.data(),
                     {"m", "current position (x, y, z) of each node (N, 3)"});
        // what PD users look at in ParaView (LAMMPS and Peridigm write the same): velocity and
        // displacement as vectors, the reference position, the node volume
        std::vector<double> ref(3 * n), vel(3 * n), disp(3 * n);
        for (std::size_t q = 0; q < n; ++q) {
          const auto r = s.reference_position(b + q), v = s.velocity(b + q);
          for (int a = 0; a < 3; ++a) {
            ref[3 * q + a] = r[a];
            vel[3 * q + a] = v[a];
            disp[3 * q + a] = xyz[3 * q + a] - r[a];
          }
        }
        f.write_rows("/reference_position", N, 3, b, n, ref.data(),
                     {"m", "reference (initial lattice) position (x, y, z) of each node (N, 3)"});
        f.write_rows("/velocity", N, 3, b, n, vel.data(),
                     {"m/s", "velocity (v_x, v_y, v_z) of each node (N, 3)"});
        f.write_rows("/displacement", N, 3, b, n, disp.data(),
                     {"m", "displacement (current - reference position) of each node (N, 3)"});
        const char* names[3] = {"/reference_position_x", "/reference_position_y",
                                "/reference_position_z"};
        for (std::size_t a = 0; a < 3; ++a) {
          for (std::size_t q = 0; q < n; ++q) column[q] = ref[3 * q + a];
          f.write_columns(names[a], 0, N, b, n, column.data(), 0,
                          {"m", std::string("reference ") + "xyz"[a] +
                                    " of each node (a column of /reference_position)"});
        }
        std::fill(column.begin(), column.end(), s.node_volume());
        f.write_columns("/volume", 0, N, b, n, column.data(), 0,
                        {"m^3", "volume of each node (spacing^3)"});
        std::vector<std::int32_t> cells(n);
        for (std::size_t q = 0; q < n; ++q) cells[q] = std::int32_t(b + q);
        f.write_columns("/connectivity", N, b, n, cells.data(),
                        {"1", "XDMF Polyvertex connectivity: node index of each cell (0..N-1)"});
        // (the own nodes' slots are consecutive)
        f.write_columns("/velocity_x", 0, N, b, n, s.vx.data() + (n ? s.kinematic_slot(b) : 0), 0,
                        {"m/s", "x-velocity of each node (the impact direction)"});
        for (std::size_t q = 0; q < n; ++q) {
          const std::size_t i = b + q;
          const auto v = s.velocity(i);
          column[q] = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
          body[q] = s.active(i) ? s.body_of(i) : -1;
        }
        f.write_columns("/speed", 0, N, b, n, column.data(), 0, {"m/s", "speed |v| of each node"});
        f.write_columns("/damage", 0, N, b, n, damage.data(), 0,
                        {"1", "damage of each node: fraction of its initial bonds broken, 0..1"});
        f.write_columns("/material", N, b, n, body.data(),
                        {"1", "body id of each node: 0 impactor, 1 column (target), -1 removed"});
      },
      [&](h5::File& f) { snapshot_attributes(app, s, f); },
      [&](const std::string& what) { return what + " (snapshot " + path + ")"; });
}

void write_xdmf(const App& app, const std::vector<std::pair<std::size_t, double>>& snaps,
                std::size_t N) {
  std::vector<xdmf::Grid> grids;
  for (const auto& [idx, t] : snaps) {
    const std::string f = snapshot_name(idx);
    std::string grid = "t";
    grid += std::to_string(idx);
    xdmf::Grid g{grid, {}, {f, "/position", {N, 3}},
                 {},   t,  {f, "/connectivity", {N}, xdmf::NumberType::int32}};
    for (const char* a : {"speed", "damage", "velocity_x", "volume"})
      g.attributes.push_back({a, {f, std::string("/") + a, {N}}});
    for (const char* a : {"velocity", "displacement", "reference_position"})
      g.attributes.push_back({a, {f, std::string("/") + a, {N, 3}}});
    g.attributes.push_back({"material", {f, "/material", {N}, xdmf::NumberType::int32}});
    grids.push_back(std::move(g));
  }
  xdmf::write(app.output("snapshots.xdmf").string(), "impact", grids, xdmf::Collection::temporal);
}

} // namespace

// `mpirun -np P impact` spreads the one run over P ranks (domain decomposition, bit-identical to
// one rank); rank 0 writes every output.
int main(int argc, char** argv) {
  MpiSession mpi(argc, argv);
  App app("impact", "bond-based peridynamic impact of steel on granite (paper Secs. 5-6)");
  return run_workflow(app, [&]() -> int {
    // 1. parameters
    if (!app.parse(argc, argv, declare)) return 0;
    Setup su = parse(app.prm);
    {
      // a snapshot after the end would silently never be written: an error when the user asked
      // for it; the default times are cut to the run (with a note)
      std::vector<double> kept;
      for (double t : su.output_times) {
        if (t <= su.problem.end_time) {
          kept.push_back(t);
        } else if (app.origin("output/times") != "default") {
          require_in_range("output/times", t, 0., su.problem.end_time);
        }
      }
      if (kept.size() != su.output_times.size())
        std::cerr << "[impact] note: default output/times after solver/end_time dropped"
                  << std::endl;
      su.output_times = kept;
    }
    if (su.threads > 0) omp_set_num_threads(su.threads);
    const bool root = mpi.rank() == 0;
    if (root)
      h5::write_text_atomic(app.output("parameters.prm").string(), app.resolved_parameters());
    // the checkpoint must match everything but the output/debug choices
    const std::string sig_text = strip_subsections(app.resolved_parameters(), {"output", "debug"});
    const std::string signature = std::to_string(fnv(sig_text)) + "-" + git_revision();

    // 2.-4. the one library driver (run_impact): bodies, stable step landing on end_time,
    // resume, stepping; this workflow adds snapshots, extra tracers and progress.
    ImpactProblem problem = su.problem;
    problem.field_times = su.output_times;
    problem.energy_interval = su.energy_interval;
    const std::size_t column = problem.target_body;
    std::vector<std::size_t> extra_nodes;
    Tracers extra;
    std::vector<double> saved_extra_times, saved_extra_data; // from a checkpoint
    std::vector<std::pair<std::size_t, double>> snaps;       // (output index, actual time)
    std::unique_ptr<Progress> prog;
    bool resumed = false;
    std::size_t first_step = 0;
    ImpactObserver obs;
    obs.start = [&](System& sys, bool was_resumed) {
      resumed = was_resumed;
      first_step = sys.steps_done();
      const std::size_t total = static_cast<std::size_t>(std::llround(problem.end_time / sys.dt()));
      const std::size_t half_bonds = sys.half_bonds(); // collective
      if (root)
        std::cerr << "[impact] " << sys.size() << " nodes, " << half_bonds << " half-bonds, "
                  << sys.stencil_size() << " stencil bonds per node, dt = " << sys.dt()
                  << " s (S = " << problem.options.safety_factor << " x " << sys.stable_time_step()
                  << " s, contact travel bound " << sys.kinematic_time_step() << " s), "
                  << omp_get_max_threads() << " thread(s) x " << mpi.ranks() << " rank(s), kernel "
                  << active_kernel_isa() << std::endl;
      if (resumed && root)
        std::cerr << "[impact] resumed from checkpoint at step " << sys.steps_done() << std::endl;
      if (!resumed) {
        for (const auto& p : su.extra_points) extra_nodes.push_back(sys.nearest_node(p));
        extra = Tracers(sys, extra_nodes);
        sys.share_nodes(extra_nodes); // (collective) held on every rank from now on
        if (!extra_nodes.empty()) extra.record(sys);
      } else {
        extra = Tracers(sys, extra_nodes);
        extra.restore(std::move(saved_extra_times), std::move(saved_extra_data));
      }
      if (root) prog = std::make_unique<Progress>("impact", total);
    };
    obs.step_nodes = [&](const System&) { return extra_nodes; };
    obs.field = [&](const System& sys, std::size_t index) { write_snapshot(app, sys, index); };
    std::vector<Fragment> frags;
    obs.finish = [&](const System& sys) {
      const auto& b = sys.bodies()[column];
      frags = find_fragments(sys, b.origin[0] + (double(b.n[0]) - 1.5) * sys.options().spacing);
    };
    obs.step = [&](const System& sys) {
      if (!extra_nodes.empty()) extra.record(sys);
      if (prog) prog->update(sys.steps_done());
      if (su.kill_after && !resumed && sys.steps_done() == su.kill_after) kill(getpid(), SIGKILL);
    };
    ImpactControl ctl;
    ctl.checkpoint_path = app.output("checkpoint.h5").string();
    ctl.signature = signature;
    ctl.checkpoint_interval = su.checkpoint_interval;
    ctl.save_extra = [&](h5::File& f) {
      std::vector<double> nodes(extra_nodes.begin(), extra_nodes.end());
      f.write("/extra_tracer_nodes", nodes, {"1", "node index of each extra tracer"});
      if (!extra_nodes.empty()) {
        f.write("/extra_tracer_times", extra.times(), {"s", "time of each extra-tracer sample"});
        f.write("/extra_tracer_data", extra.raw(),
                {"m, m/s, m/s, m/s", "per sample, per extra tracer: x, v_x, |v_perp|, |v| "
                                     "(flattened)"});
      }
    };
    ctl.load_extra = [&](const h5::File& f) { // applied in obs.start, which has the System
      for (double v : f.read_doubles("/extra_tracer_nodes")) extra_nodes.push_back(std::size_t(v));
      if (!extra_nodes.empty()) {
        saved_extra_times = f.read_doubles("/extra_tracer_times");
        saved_extra_data = f.read_doubles("/extra_tracer_data");
      }
    };
    if (mpi.ranks() > 1) ctl.domain = MPI_COMM_WORLD;
    const ImpactResult res = run_impact(problem, {}, obs, ctl);
    if (prog) prog->finish();
    double rss_mb = 0.; // the largest peak resident set of any rank
    {
      rusage r{};
      getrusage(RUSAGE_SELF, &r);
      const double mine = double(r.ru_maxrss) / 1024.;
      MPI_Reduce(&mine, &rss_mb, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
    }
    if (!root) return 0; // every rank holds the same result: rank 0 writes it
    // snapshots: every output time reached, at its actual time (also those written before a
    // resume: their times come back with the run's field records)
    for (std::size_t k = 0; k < res.field_times.size(); ++k) {
      snaps.emplace_back(k, res.field_times[k]);
      app.adopt(snapshot_name(k)); // written before a resume: still this run's
    }
    const std::size_t n_nodes = res.nodes;
    write_xdmf(app, snaps, n_nodes);
    const std::size_t steps_here = res.steps - first_step;
    const double run_s = res.seconds_stepping;
    const double setup_s = res.seconds - run_s;
    const double ns_per_half_bond =
        steps_here ? run_s / (double(steps_here) * double(res.half_bonds)) * 1e9 : NAN;

    // 5. measurements (the wave-speed fit and spall come from the driver)
    const auto& fit = res.fit;
    const auto& tracers = res.tracers;
    const double up = impedance_match_particle_speed(steel_4340_hugoniot(),
                                                     westerly_granite_hugoniot(), su.problem.speed);
    const auto hug = westerly_granite_hugoniot();
    const double U = hug.c0 + hug.s * up; // eq. (34)
    const double h = su.problem.options.spacing;
    const double Lx = problem.bodies[column].size[0];
    const double c_pred = res.predicted_wave_speed;
    const Material& g = problem.bodies[column].material;
    // continuum P-wave speed of the model: bond-based sqrt(9K / 5rho) (nu = 1/4), state-based
    // sqrt((K + 4G/3) / rho)
    const bool state_based = is_state_based(su.problem.options.bond_model);
    const double c_cont = state_based
                              ? std::sqrt((g.bulk_modulus + 4. * g.shear_modulus / 3.) / g.density)
                              : std::sqrt(9. * g.bulk_modulus / (5. * g.density));
    const bool spall = res.spall.spalled;
    const double mom_err = res.momentum_error;
    const double en_err = std::abs(res.energy_change);
    const std::vector<double>& checks = res.energy_samples;
    std::vector<std::size_t> tracer_nodes = tracers.nodes();
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    const bool wave_detected = std::isfinite(fit.speed) && fit.speed > 0.;

    // 6. outputs
    {
      std::ostringstream thresholds; // (the stream's default precision, as the comment always had)
      thresholds << "first-motion time of each centre-line tracer (speed > "
                 << (su.problem.threshold_fraction * su.problem.speed)
                 << " m/s) and bulk-front time of its cross-section (mean x-velocity > "
                 << res.section_arrivals.threshold() << " m/s)";
      CsvTable csv(thresholds.str(),
                   {"reference_x_m", "arrival_time_s", "used_in_fit", "section_arrival_time_s"},
                   10);
      const auto& section_t = res.section_arrivals.times(); // one per slab, as the tracers
      for (std::size_t q = 0; q < tracer_nodes.size(); ++q) {
        const double x = tracers.reference_x(q);
        csv.row(x, tracers.arrival_time(q, (su.problem.threshold_fraction * su.problem.speed)),
                (x >= su.problem.fit_from * Lx && x <= su.problem.fit_to * Lx ? 1 : 0),
                (q < section_t.size() ? section_t[q] : NAN));
      }
      h5::write_text_atomic(app.output("arrival_times.csv").string(), csv.text());
      CsvTable tv(
          "x-velocity [m/s] of tracers at 1/4, 1/2, 3/4 of the column and its rear face",
          {"time_s", "vx_quarter_m_s", "vx_half_m_s", "vx_three_quarter_m_s", "vx_rear_m_s"}, 8);
      const std::size_t nq = tracer_nodes.size();
      const std::size_t stride = std::max<std::size_t>(1, tracers.samples() / 4000);
      for (std::size_t n = 0; n < tracers.samples(); n += stride)
        tv.row(tracers.times()[n], tracers.vx(n, nq / 4), tracers.vx(n, nq / 2),
               tracers.vx(n, 3 * nq / 4), tracers.vx(n, nq - 1));
      h5::write_text_atomic(app.output("tracer_velocity.csv").string(), tv.text());
      CsvTable fr(
          "connected pieces over intact bonds at the end, largest first (at most 50): body "
          "0 impactor, 1 column; mass-weighted centroid and velocity; touches_rear_face 1/0",
          {"fragment", "body", "nodes", "mass_kg", "centroid_x_m", "centroid_y_m", "centroid_z_m",
           "velocity_x_m_s", "velocity_y_m_s", "velocity_z_m_s", "touches_rear_face"});
      for (std::size_t k = 0; k < std::min<std::size_t>(frags.size(), 50); ++k) {
        const auto& f = frags[k];
        fr.row(k, f.body, f.nodes, f.mass, f.centroid[0], f.centroid[1], f.centroid[2],
               f.velocity[0], f.velocity[1], f.velocity[2], f.touches_rear_face);
      }
      h5::write_text_atomic(app.output("fragments.csv").string(), fr.text());
      CsvTable ec("global checks every " + std::to_string(su.energy_interval) + " steps",
                  {"time_s", "kinetic_J", "elastic_J", "contact_J", "total_J", "momentum_x_kg_m_s",
                   "momentum_y_kg_m_s", "momentum_z_kg_m_s"},
                  12);
      for (std::size_t r = 0; r + 8 <= checks.size(); r += 8)
        ec.row_of(std::span<const double>(checks.data() + r, 8));
      h5::write_text_atomic(app.output("energy.csv").string(), ec.text());
      if (!extra_nodes.empty()) {
        std::vector<std::string> columns{"time_s"};
        for (std::size_t q = 0; q < extra_nodes.size(); ++q)
          for (const char* what : {"x_", "vx_", "speed_"})
            columns.push_back(what + std::to_string(q));
        CsvTable xt("extra tracers (nearest nodes to tracers/extra_points): x-position [m], "
                    "x-velocity and speed [m/s]",
                    std::move(columns), 8);
        const std::size_t stride = std::max<std::size_t>(1, extra.samples() / 4000);
        for (std::size_t n = 0; n < extra.samples(); n += stride) {
          xt.cell(extra.times()[n]);
          for (std::size_t q = 0; q < extra_nodes.size(); ++q)
            xt.cell(extra.x(n, q)).cell(extra.vx(n, q)).cell(extra.speed(n, q));
          xt.end_row();
        }
        h5::write_text_atomic(app.output("extra_tracers.csv").string(), xt.text());
      }
    }
    const bool strong = su.problem.speed > 3000.;
    // the homogeneous rows of the paper's Tables 2 and 3 (reference-values.csv)
    StudyCase homogeneous;
    homogeneous.paper_case = "homogeneous";
    const double paper_speed =
        paper_value(default_reference_file(), homogeneous, su.problem.speed, {2, 3});
    const std::string summary = json_object({
        {"workflow", json_string("impact")},
        {"git_revision", json_string(git_revision())},
        {"impact_speed_m_s", json_number(su.problem.speed)},
        {"spacing_m", json_number(h)},
        {"nodes", std::to_string(res.nodes)},
        {"half_bonds", std::to_string(res.half_bonds)},
        {"wave_speed_m_s", json_number(wave_detected ? fit.speed : NAN)},
        {"wave_detected", wave_detected ? "true" : "false"},
        {"bulk_front_speed_m_s", json_number(res.section_fit.speed)},
        {"bulk_front_speed_stderr_m_s", json_number(res.section_fit.stderr)},
        {"bulk_front_threshold_m_s", json_number(res.section_arrivals.threshold())},
        {"kernel_isa", json_string(active_kernel_isa())},
        {"stable_dt_s", json_number(res.stable_dt)},
        {"contact_travel_dt_s", json_number(res.contact_travel_dt)},
        {"wave_speed_stderr_m_s", json_number(fit.stderr)},
        {"wave_speed_fit_points", std::to_string(fit.points)},
        {"predicted_lattice_wave_speed_m_s", json_number(c_pred)},
        {"continuum_wave_speed_m_s", json_number(c_cont)},
        {"particle_velocity_m_s", json_number(up)},
        {"hugoniot_shock_speed_m_s", json_number(U)},
        {"paper_wave_speed_m_s", json_number(paper_speed)},
        {"spall", spall ? "true" : "false"},
        {"spall_connectivity_mass_kg", json_number(res.spall.mass)},
        {"spall_damage_plane", res.damage_plane.found ? "true" : "false"},
        {"spall_damage_plane_x_m", json_number(res.damage_plane.x)},
        {"spall_damage_plane_thickness_m", json_number(res.damage_plane.thickness)},
        {"spall_damage_plane_first_time_s", json_number(res.damage_plane_time)},
        {"rear_ejection_first_time_s", json_number(res.ejection_time)},
        {"rear_ejection_mass_fraction_last",
         json_number(res.rear_ejection.empty() ? NAN : res.rear_ejection.back().mass_fraction)},
        {"rear_ejection_mean_speed_last_m_s",
         json_number(res.rear_ejection.empty() ? NAN : res.rear_ejection.back().mean_speed)},
        {"bulk_speed_last_m_s",
         json_number(res.rear_ejection.empty() ? NAN : res.rear_ejection.back().bulk_speed)},
        {"fragments", std::to_string(frags.size())},
        {"momentum_rel_error", json_number(mom_err)},
        {"energy_rel_error", json_number(en_err)},
        {"steps", std::to_string(res.steps)},
        {"dt_s", json_number(res.dt)},
        {"end_time_s", json_number(double(res.steps) * res.dt)},
        {"ns_per_half_bond", json_number(ns_per_half_bond)},
        {"seconds_stepping", json_number(run_s)},
        {"seconds_setup", json_number(setup_s)},
        {"peak_rss_mb", json_number(ru.ru_maxrss / 1024.)},
        {"peak_rss_mb_max_over_ranks", json_number(rss_mb)},
        {"threads", std::to_string(omp_get_max_threads())},
        {"ranks", std::to_string(mpi.ranks())},
        {"resumed_from_checkpoint", resumed ? "true" : "false"},
        {"state_hash", json_string(std::to_string(res.state_hash))},
    });
    h5::write_text_atomic(app.output("summary.json").string(), summary + "\n");

    bool figures = false;
    if (su.plots) figures = run_plot_script("plot_impact.py", {app.output_dir().string()});

    std::ostringstream md;
    md << "# Impact: steel on Westerly granite at " << su.problem.speed << " m/s\n\n"
       << (state_based ? "State-based peridynamics (linear peridynamic solid, influence "
                       : "Bond-based peridynamics (")
       << (state_based ? to_string(su.problem.options.influence_function) + ")"
                       : to_string(su.problem.options.bond_model) + " bonds, eq. (33))")
       << ", "
       << "spacing " << h * 1e3 << " mm, horizon " << su.problem.options.horizon_factor
       << " spacings, partial volume " << to_string(su.problem.options.partial_volume)
       << ", surface correction " << to_string(su.problem.options.surface_correction)
       << ", contact " << (su.problem.options.contact.enabled ? "on" : "off") << "; " << res.nodes
       << " nodes, " << res.half_bonds << " half-bonds; dt = " << fmt(res.dt, 4)
       << " s (S = " << su.problem.options.safety_factor << "), " << res.steps << " steps to "
       << fmt(double(res.steps) * res.dt * 1e6, 5) << " us; git " << git_revision() << ".\n\n"
       << "| quantity | this run | paper |\n|---|---|---|\n"
       << "| wave speed from tracer first-motion times [m/s] | "
       << (wave_detected ? fmt(fit.speed) + " ± " + fmt(fit.stderr, 3) + " (" +
                               std::to_string(fit.points) + " tracers)"
                         : std::string("no wave detected"))
       << " | " << (std::isfinite(paper_speed) ? fmt(paper_speed) : std::string("-")) << " |\n"
       << "| bulk-front speed: cross-section mean x-velocity above "
       << fmt(res.section_arrivals.threshold(), 3) << " m/s [m/s] | "
       << (res.section_fit.detected
               ? fmt(res.section_fit.speed) + " ± " + fmt(res.section_fit.stderr, 3) + " (" +
                     std::to_string(res.section_fit.points) + " sections)"
               : std::string("no front detected"))
       << " | - |\n"
       << "| long-wave speed the lattice predicts, sqrt(C11/rho) [m/s] | " << fmt(c_pred)
       << " | - |\n"
       << (state_based ? "| state-based continuum sqrt((K + 4G/3)/rho) [m/s] | "
                       : "| bond-based continuum sqrt(9K/(5 rho)) [m/s] | ")
       << fmt(c_cont) << " | - |\n"
       << "| measured longitudinal speed of Westerly granite [m/s] | - | 5330 |\n"
       << "| particle speed u_p, impedance match (Steinberg 4340 / eq. (34)) [m/s] | " << fmt(up)
       << " | "
       << (su.problem.speed == 100.    ? "86.5"
           : su.problem.speed == 4000. ? "2924"
                                       : "-")
       << " |\n"
       << "| Hugoniot shock speed U = 2.10 km/s + 1.63 u_p [m/s] | " << fmt(U) << " | "
       << (su.problem.speed == 100.    ? "2241"
           : su.problem.speed == 4000. ? "6866"
                                       : "-")
       << " |\n"
       << "| rear-face spall, connectivity (a piece broken off the rear face) | "
       << (spall ? "yes" : "no") << " | "
       << (su.problem.speed == 100. ? "yes (Fig. 9, by 1876 us)" : "no") << " |\n"
       << "| rear-face spall, damage plane (mean slab damage >= "
       << su.problem.spall_damage_threshold << ", rear part moving away) | "
       << (res.damage_plane.found
               ? "yes: plane at x = " + fmt(res.damage_plane.x * 1e3, 4) + " mm, " +
                     fmt(res.damage_plane.thickness * 1e3, 3) + " mm thick, first seen at " +
                     fmt(res.damage_plane_time * 1e6, 4) + " us"
               : std::string("no"))
       << " | Fig. 9: a section broken away at the right end by 1876 us |\n"
       << "| rear-end ejection (rear " << 100. * su.problem.spall_rear_fraction
       << " % faster than the median + " << su.problem.spall_speed_excess
       << " m/s) at the last output time | "
       << (res.rear_ejection.empty()
               ? std::string("-")
               : fmt(100. * res.rear_ejection.back().mass_fraction, 3) +
                     " % of the column mass at " + fmt(res.rear_ejection.back().mean_speed, 4) +
                     " m/s; median " + fmt(res.rear_ejection.back().bulk_speed, 3) + " m/s")
       << " | Sec. 6.2 at 250 us: spall leaves above 99 m/s, most of the column 20-30 m/s |\n"
       << "| momentum error, energy change | " << fmt(mom_err, 3) << ", " << fmt(en_err, 3)
       << " | - |\n\n"
       << (strong ? "At this speed the shock is strong (U above the longitudinal speed): the "
                    "tracer speed should follow the Hugoniot.\n\n"
                  : "At this speed the shock is weak (U below the longitudinal speed): the "
                    "first motion travels at the elastic wave speed.\n\n")
       << "Energy is not conserved when bonds break or yield (dissipation); the figure is "
          "reported, not asserted. Spall: a fragment of the column other than the largest, "
          "touching the rear face, with at least 0.1 % of the column mass.\n\n";
    if (figures)
      md << "![Tracer first-motion times and the fit](arrival_times.png)\n\n"
         << "![Mid-plane speed and damage at the output times](midplane.png)\n\n";
    else
      md << "(figures not made: see the warning on stderr)\n\n";
    md << "Files: `snapshots.xdmf` + `snapshot_*.h5` (ParaView), `arrival_times.csv`, "
          "`tracer_velocity.csv`, `fragments.csv`, `energy.csv` (energies and momentum over "
          "time), `summary.json`, `parameters.prm`.\n";
    h5::write_text_atomic(app.output("report.md").string(), md.str());
    std::filesystem::remove(ctl.checkpoint_path); // complete: the checkpoint has done its job
    std::filesystem::remove(peridynamics::previous_checkpoint_path(ctl.checkpoint_path));
    std::cerr << "[impact] wave speed "
              << (wave_detected ? fmt(fit.speed) + " +- " + fmt(fit.stderr, 3) + " m/s"
                                : std::string("no wave detected"))
              << ", bulk front "
              << (res.section_fit.detected ? fmt(res.section_fit.speed) + " m/s"
                                           : std::string("none"))
              << ", spall " << (spall ? "yes" : "no") << "; wrote "
              << app.output("report.md").string() << std::endl;
    return 0;
  });
}

// The impact workflow's snapshots (HDF5 + XDMF for ParaView) and CSV tables.
#include "impact_workflow.h"

#include "periscale/core/hdf5_io.h"
#include "periscale/core/hdf5_parallel.h"
#include "periscale/core/xdmf.h"
#include "periscale/workflows/csv.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <span>
#include <sstream>

namespace periscale::workflows::impact {

using namespace periscale::peridynamics;

namespace {
void snapshot_attributes(const App& app, const System& s, h5::File& f) {
  f.attribute("/", "time_s", s.time());
  f.attribute("/", "step", static_cast<std::int64_t>(s.steps_done()));
  f.attribute("/", "parameters", app.resolved_parameters());
  f.attribute("/", "git_revision", std::string(git_revision()));
  f.attribute("/", "spacing_m", s.options().spacing);
}

} // namespace

std::string snapshot_name(std::size_t index) {
  std::ostringstream name;
  name << "snapshot_" << std::setw(3) << std::setfill('0') << index << ".h5";
  return name.str();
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
        // one cell per present node: a shaped body's lattice box holds removed nodes, which
        // ParaView must not draw (the cells of each rank follow the earlier ranks')
        std::vector<std::int32_t> cells;
        for (std::size_t q = 0; q < n; ++q)
          if (s.active(b + q)) cells.push_back(std::int32_t(b + q));
        std::uint64_t first_cell = 0; // the cells of the ranks before this one
        double running[1] = {0.};
        s.sum_along_ranks(running, 1, [&](double* acc) {
          first_cell = std::uint64_t(acc[0]);
          acc[0] += double(cells.size());
        });
        const std::uint64_t M = std::uint64_t(running[0]); // (every rank: the last rank's sum)
        f.write_columns("/connectivity", M, first_cell, cells.size(), cells.data(),
                        {"1", "XDMF Polyvertex connectivity: node index of each cell, one per "
                              "present node"});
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
                std::size_t N, std::size_t cells) {
  if (cells == 0) cells = N;
  std::vector<xdmf::Grid> grids;
  for (const auto& [idx, t] : snaps) {
    const std::string f = snapshot_name(idx);
    std::string grid = "t";
    grid += std::to_string(idx);
    xdmf::Grid g{grid, {}, {f, "/position", {N, 3}},
                 {},   t,  {f, "/connectivity", {cells}, xdmf::NumberType::int32}};
    for (const char* a : {"speed", "damage", "velocity_x", "volume"})
      g.attributes.push_back({a, {f, std::string("/") + a, {N}}});
    for (const char* a : {"velocity", "displacement", "reference_position"})
      g.attributes.push_back({a, {f, std::string("/") + a, {N, 3}}});
    g.attributes.push_back({"material", {f, "/material", {N}, xdmf::NumberType::int32}});
    grids.push_back(std::move(g));
  }
  xdmf::write(app.output("snapshots.xdmf").string(), "impact", grids, xdmf::Collection::temporal);
}

void write_tables(const App& app, const Setup& su, const Run& run) {
  const ImpactResult& res = run.result;
  const auto& tracers = res.tracers;
  const std::vector<std::size_t> tracer_nodes = tracers.nodes();
  const double Lx = su.problem.bodies[su.problem.target_body].size[0];
  const std::vector<double>& checks = res.energy_samples;
  const auto& frags = run.fragments;
  const auto& extra_nodes = run.extra_nodes;
  const auto& extra = run.extra;
  {
    std::ostringstream thresholds; // (the stream's default precision, as the comment always had)
    thresholds << "first-motion time of each centre-line tracer (speed > "
               << (su.problem.threshold_fraction * su.problem.speed)
               << " m/s) and bulk-front time of its cross-section (mean x-velocity > "
               << res.section_arrivals.threshold() << " m/s)";
    CsvTable csv(thresholds.str(),
                 {"reference_x_m", "arrival_time_s", "used_in_fit", "section_arrival_time_s"}, 10);
    const auto& section_t = res.section_arrivals.times(); // one per slab, as the tracers
    for (std::size_t q = 0; q < tracer_nodes.size(); ++q) {
      const double x = tracers.reference_x(q);
      csv.row(x, tracers.arrival_time(q, (su.problem.threshold_fraction * su.problem.speed)),
              (x >= su.problem.fit_from * Lx && x <= su.problem.fit_to * Lx ? 1 : 0),
              (q < section_t.size() ? section_t[q] : NAN));
    }
    h5::write_text_atomic(app.output("arrival_times.csv").string(), csv.text());
    CsvTable tv("x-velocity [m/s] of tracers at 1/4, 1/2, 3/4 of the column and its rear face",
                {"time_s", "vx_quarter_m_s", "vx_half_m_s", "vx_three_quarter_m_s", "vx_rear_m_s"},
                8);
    const std::size_t nq = tracer_nodes.size();
    const std::size_t stride = std::max<std::size_t>(1, tracers.samples() / 4000);
    for (std::size_t n = 0; n < tracers.samples(); n += stride)
      tv.row(tracers.times()[n], tracers.vx(n, nq / 4), tracers.vx(n, nq / 2),
             tracers.vx(n, 3 * nq / 4), tracers.vx(n, nq - 1));
    h5::write_text_atomic(app.output("tracer_velocity.csv").string(), tv.text());
    CsvTable fr("connected pieces over intact bonds at the end, largest first (at most 50): body "
                "0 impactor, 1 column; mass-weighted centroid and velocity; touches_rear_face 1/0",
                {"fragment", "body", "nodes", "mass_kg", "centroid_x_m", "centroid_y_m",
                 "centroid_z_m", "velocity_x_m_s", "velocity_y_m_s", "velocity_z_m_s",
                 "touches_rear_face"});
    for (std::size_t k = 0; k < std::min<std::size_t>(frags.size(), 50); ++k) {
      const auto& f = frags[k];
      fr.row(k, f.body, f.nodes, f.mass, f.centroid[0], f.centroid[1], f.centroid[2], f.velocity[0],
             f.velocity[1], f.velocity[2], f.touches_rear_face);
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
}

} // namespace periscale::workflows::impact

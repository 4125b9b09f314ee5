// The outputs of a problem of the user's own: the load-time curve of every boundary condition,
// the probes, damage, energies, the crack, summary.json and report.md (rank 0).
#include "impact_workflow.h"

#include "periscale/core/hdf5_io.h"
#include "periscale/workflows/csv.h"

#include <algorithm>
#include <cmath>
#include <span>
#include <sstream>

namespace periscale::workflows::impact {

using namespace periscale::peridynamics;

namespace {

void write_tables(const App& app, const Setup& su, const SpecimenRun& run) {
  const SpecimenResult& r = run.result;
  const auto& up = su.user;
  const std::size_t S = r.times.size(), B = up.boundaries.size();
  if (B > 0) {
    std::vector<std::string> cols{"time_s"};
    for (const auto& c : up.boundaries)
      for (const char* q : {"reaction_x_N", "reaction_y_N", "reaction_z_N", "prescribed_x_m",
                            "prescribed_y_m", "prescribed_z_m"})
        cols.push_back(c.name + "_" + q);
    CsvTable t("per boundary condition: the force it applies on the body over the step ending at "
               "the sample (the reaction a load cell reads, with the opposite sign) and the "
               "prescribed displacement (NaN: free component)",
               std::move(cols), 10);
    for (std::size_t s = 0; s < S; ++s) {
      t.cell(r.times[s]);
      for (std::size_t c = 0; c < B; ++c) {
        for (int a = 0; a < 3; ++a) t.cell(r.reactions[(s * B + c) * 3 + a]);
        for (int a = 0; a < 3; ++a) t.cell(r.boundary_displacement[(s * B + c) * 3 + a]);
      }
      t.end_row();
    }
    h5::write_text_atomic(app.output("load_time.csv").string(), t.text());
  }
  const std::size_t NL = up.loads.size();
  if (NL > 0) {
    std::vector<std::string> cols{"time_s"};
    for (const auto& l : up.loads)
      for (const char* q : {"force_x_N", "force_y_N", "force_z_N"})
        cols.push_back(l.name + "_" + q);
    CsvTable t("per load (traction, body force): the total force it applies (nodes x value x "
               "h^2 or h^3 x f(t))",
               std::move(cols), 10);
    for (std::size_t s = 0; s < S; ++s) {
      t.cell(r.times[s]);
      for (std::size_t k = 0; k < NL * 3; ++k) t.cell(r.load_forces[s * NL * 3 + k]);
      t.end_row();
    }
    h5::write_text_atomic(app.output("loads.csv").string(), t.text());
  }
  const std::size_t Q = r.point_nodes.size();
  if (Q > 0) {
    std::vector<std::string> cols{"time_s"};
    for (const auto& p : up.points)
      for (const char* q : {"ux_m", "uy_m", "uz_m", "vx_m_s", "vy_m_s", "vz_m_s"})
        cols.push_back(p.name + "_" + q);
    CsvTable u("point probes (lines: NAME_0 .. NAME_n-1): displacement and velocity of the node "
               "nearest each point",
               std::move(cols), 10);
    for (std::size_t s = 0; s < S; ++s) {
      u.cell(r.times[s]);
      for (std::size_t k = 0; k < Q * 6; ++k) u.cell(r.point_data[s * Q * 6 + k]);
      u.end_row();
    }
    h5::write_text_atomic(app.output("probes.csv").string(), u.text());
  }
  const std::size_t L = up.planes.size();
  if (L > 0) {
    std::vector<std::string> cols{"time_s"};
    for (const auto& p : up.planes)
      for (const char* q : {"vx_m_s", "vy_m_s", "vz_m_s"}) cols.push_back(p.name + "_" + q);
    CsvTable t("plane probes: mass-weighted mean velocity of the nodes within h/2 of the plane",
               std::move(cols), 10);
    for (std::size_t s = 0; s < S; ++s) {
      t.cell(r.times[s]);
      for (std::size_t k = 0; k < L * 3; ++k) t.cell(r.plane_velocity[s * L * 3 + k]);
      t.end_row();
    }
    h5::write_text_atomic(app.output("planes.csv").string(), t.text());
  }
  {
    const std::size_t nb = up.bodies.size();
    std::vector<std::string> cols{"time_s"};
    for (const auto& b : up.bodies) {
      cols.push_back(b.name + "_mean_damage");
      cols.push_back(b.name + "_broken_half_bonds");
    }
    CsvTable t("per body: mean damage of its nodes and its broken half-bonds (open pre-cracks "
               "included; closed ones, bond_cut, are not broken bonds)",
               std::move(cols), 10);
    for (std::size_t s = 0; s < S; ++s) {
      t.cell(r.times[s]);
      for (std::size_t b = 0; b < nb; ++b)
        t.cell(r.body_damage[s * nb + b]).cell(r.body_broken[s * nb + b]);
      t.end_row();
    }
    h5::write_text_atomic(app.output("damage.csv").string(), t.text());
  }
  {
    CsvTable t("global checks every " + std::to_string(su.energy_interval) +
                   " steps: total - boundary work - initial = minus what fracture, plasticity and "
                   "contact dissipated",
               {"time_s", "kinetic_J", "elastic_J", "contact_J", "total_J", "boundary_work_J",
                "momentum_x_kg_m_s", "momentum_y_kg_m_s", "momentum_z_kg_m_s"},
               12);
    for (std::size_t k = 0; k + 9 <= r.energy_samples.size(); k += 9)
      t.row_of(std::span<const double>(r.energy_samples.data() + k, 9));
    h5::write_text_atomic(app.output("energy.csv").string(), t.text());
  }
  {
    // the crack: the reference midpoints of the bonds broken since t = 0 at each output time
    // (each bond once), with the time as an attribute; pre-cracks are not in it
    auto f = h5::File::create(app.output("crack.h5").string());
    std::vector<double> counts;
    for (std::size_t k = 0; k < r.field_times.size(); ++k) {
      const auto& pts = r.crack_points[k];
      const std::string name = "/t" + std::to_string(k) + "_midpoints";
      f.write(name, {pts.size() / 3, 3}, pts.data(),
              {"m", "reference midpoints (x, y, z) of the bonds broken since t = 0 at output "
                    "time " +
                        std::to_string(k) + " (attribute time_s)"});
      f.attribute(name, "time_s", r.field_times[k]);
      counts.push_back(double(pts.size() / 3));
    }
    f.write("/field_times", r.field_times, {"s", "time of each output"});
    f.write("/broken_bonds", counts, {"1", "bonds broken since t = 0 at each output time"});
    f.commit();
  }
}

// crack_tip.csv: per crack-tip probe, the tip along its path and its speed between output times
void write_crack_tips(const App& app, const Setup& su, const SpecimenRun& run) {
  const auto& probes = su.user.crack_tips;
  const SpecimenResult& r = run.result;
  if (probes.empty()) return;
  std::vector<std::string> cols{"time_s"};
  for (const auto& c : probes)
    for (const char* q : {"tip_m", "speed_m_s", "broken_bonds_on_path"})
      cols.push_back(c.name + "_" + q);
  CsvTable t("crack-tip probes: the farthest bond broken since t = 0 along each path (distance "
             "from its start, NaN: none) and the tip's speed since the previous output time",
             std::move(cols), 10);
  std::vector<double> last(probes.size(), NAN);
  for (std::size_t f = 0; f < r.field_times.size(); ++f) {
    t.cell(r.field_times[f]);
    for (std::size_t c = 0; c < probes.size(); ++c) {
      std::size_t n = 0;
      const double tip = probes[c].tip(r.crack_points[f], &n);
      const double speed =
          f > 0 ? ((std::isnan(tip) ? 0. : tip) - (std::isnan(last[c]) ? 0. : last[c])) /
                      (r.field_times[f] - r.field_times[f - 1])
                : NAN;
      t.cell(tip).cell(speed).cell(n);
      last[c] = tip;
    }
    t.end_row();
  }
  h5::write_text_atomic(app.output("crack_tip.csv").string(), t.text());
}

} // namespace

void write_user_problem_outputs(const App& app, const Setup& su, const SpecimenRun& run,
                                int ranks) {
  write_tables(app, su, run);
  write_crack_tips(app, su, run);
  const SpecimenResult& r = run.result;
  const auto& up = su.user;
  const std::size_t S = r.times.size(), B = up.boundaries.size(), nb = up.bodies.size();
  // peak reaction magnitude of each boundary over the run
  std::vector<double> peak(B, 0.);
  for (std::size_t c = 0; c < B; ++c) peak[c] = peak_magnitude(r.reactions, S, B * 3, c * 3);
  const double E_end =
      r.energy_samples.size() >= 9 ? r.energy_samples[r.energy_samples.size() - 5] : NAN;
  const double W_end =
      r.energy_samples.size() >= 9 ? r.energy_samples[r.energy_samples.size() - 4] : NAN;
  const double ns_per_half_bond =
      r.steps && r.half_bonds ? r.seconds_stepping / (double(r.steps) * double(r.half_bonds)) * 1e9
                              : NAN;
  std::vector<std::string> bodies, conditions;
  for (std::size_t b = 0; b < nb; ++b)
    bodies.push_back(json_object(
        {{"name", json_string(up.bodies[b].name)},
         {"material", json_string(up.bodies[b].material.name)},
         {"final_mean_damage", json_number(S ? r.body_damage[(S - 1) * nb + b] : NAN)}}));
  for (std::size_t c = 0; c < B; ++c)
    conditions.push_back(json_object({{"name", json_string(up.boundaries[c].name)},
                                      {"nodes", json_number(double(r.boundary_nodes[c]))},
                                      {"peak_reaction_N", json_number(peak[c])}}));
  const std::string summary = json_object({
      {"workflow", json_string("impact")},
      {"problem", json_string("user-defined (problem/ section)")},
      {"git_revision", json_string(git_revision())},
      {"nodes", json_number(double(r.nodes))},
      {"lattice_nodes", json_number(double(run.lattice_nodes))},
      {"half_bonds", json_number(double(r.half_bonds))},
      {"steps", json_number(double(r.steps))},
      {"dt_s", json_number(r.dt)},
      {"stable_dt_s", json_number(r.stable_dt)},
      {"end_time_s", json_number(su.problem.end_time)},
      {"bodies", json_array(bodies)},
      {"boundary_conditions", json_array(conditions)},
      {"initial_energy_J", json_number(r.initial_energy)},
      {"final_total_energy_J", json_number(E_end)},
      {"boundary_work_J", json_number(W_end)},
      {"unaccounted_energy_fraction", json_number(r.unaccounted_energy)},
      {"state_hash", json_string(std::to_string(r.state_hash))},
      {"ranks", json_number(ranks)},
      {"resumed", r.resumed ? "true" : "false"},
      {"seconds", json_number(r.seconds)},
      {"seconds_stepping", json_number(r.seconds_stepping)},
      {"ns_per_half_bond_step", json_number(ns_per_half_bond)},
      {"peak_rss_mb", json_number(run.peak_rss_mb_ranks)},
  });
  h5::write_text_atomic(app.output("summary.json").string(), summary + "\n");
  std::ostringstream md;
  md << "# impact: a problem of your own\n\n"
     << "Posed by the `problem` section of "
     << (app.input_file().empty() ? "the command line" : app.input_file())
     << " (parameters.prm has every value). The paper (Demmie & Ostoja-Starzewski 2016) has no "
        "values for this problem: compare with the reference the problem file names.\n\n"
     << "| body | material | density kg/m^3 | K Pa | s0 | heterogeneity (seed " << up.seed
     << ") | final mean damage |\n|---|---|---|---|---|---|---|\n";
  for (std::size_t b = 0; b < nb; ++b) {
    const auto& m = up.bodies[b].material;
    md << "| " << up.bodies[b].name << " | " << m.name << " | " << m.density << " | "
       << m.bulk_modulus << " | " << m.critical_stretch << " | "
       << (up.heterogeneity[b].random() || up.heterogeneity[b].node_perturbation > 0.
               ? up.heterogeneity[b].describe()
               : std::string("none"))
       << " | " << (S ? r.body_damage[(S - 1) * nb + b] : NAN) << " |\n";
  }
  if (!up.loads.empty()) {
    md << "\n| load | kind | nodes | value (Pa or N/m^3) |\n|---|---|---|---|\n";
    for (std::size_t l = 0; l < up.loads.size(); ++l) {
      const auto& L = up.loads[l];
      md << "| " << L.name << " | " << (L.kind == LoadKind::traction ? "traction" : "body force")
         << " | " << r.load_nodes[l] << " | (" << L.value[0] << ", " << L.value[1] << ", "
         << L.value[2] << ") |\n";
    }
  }
  if (B) {
    md << "\n| boundary condition | nodes | peak reaction N |\n|---|---|---|\n";
    for (std::size_t c = 0; c < B; ++c)
      md << "| " << up.boundaries[c].name << " | " << r.boundary_nodes[c] << " | " << peak[c]
         << " |\n";
  }
  md << "\n- " << r.nodes << " nodes (" << run.lattice_nodes << " in the lattice boxes), "
     << r.half_bonds << " half-bonds, " << r.steps << " steps of " << r.dt << " s (stable step "
     << r.stable_dt << " s), " << ranks << " rank(s)\n"
     << "- energy: initial " << r.initial_energy << " J, final " << E_end << " J, boundary work "
     << W_end << " J; (E - E0 - W) / max(E0, |W|) = " << r.unaccounted_energy
     << " (minus the dissipated fraction; > 0 would mean instability)\n"
     << "- " << r.seconds << " s in all, " << r.seconds_stepping << " s stepping ("
     << ns_per_half_bond << " ns per half-bond and step), peak memory " << run.peak_rss_mb_ranks
     << " MB per rank\n\n"
     << "Files: load_time.csv (reaction and prescribed displacement of every boundary "
        "condition), loads.csv (the applied loads' total forces), crack_tip.csv, probes.csv, "
        "planes.csv, "
        "damage.csv, energy.csv, crack.h5 (broken-bond "
        "midpoints per output time), snapshots.xdmf "
        "(ParaView).\n";
  h5::write_text_atomic(app.output("report.md").string(), md.str());
}

} // namespace periscale::workflows::impact

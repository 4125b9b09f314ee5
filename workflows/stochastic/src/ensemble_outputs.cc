// What the gather writes of one case (ensemble_outputs.h).
#include "ensemble_outputs.h"

#include "periscale/workflows/app.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <span>
#include <sstream>

namespace periscale::workflows::detail {

using randomfields::summarize;

std::pair<double, double> wilson(std::size_t k, std::size_t n) {
  if (n == 0) return {NAN, NAN};
  const double z = 1.959964, p = double(k) / double(n), nn = double(n);
  const double c = (p + z * z / (2 * nn)) / (1 + z * z / nn);
  const double h = z * std::sqrt(p * (1 - p) / nn + z * z / (4 * nn * nn)) / (1 + z * z / nn);
  return {std::max(0., c - h), std::min(1., c + h)};
}

void add_case_row(CsvTable& table, const StudyCase& sc, double speed, const CaseStats& st,
                  const CaseColumns& col) {
  const auto [wl, wh] = wilson(st.spalls, st.n);
  table.cell(sc.name).cell("\"" + sc.label + "\"").cell(speed).cell(st.n);
  table.cell(st.wave.mean).cell(st.wave.sd).cell(st.wave.ci95).cell(st.naive_wave);
  table.cell(st.diff).cell(st.diff_ci).cell(st.paper);
  table.cell(double(st.spalls) / double(std::max<std::size_t>(1, st.n))).cell(wl).cell(wh);
  table.cell(st.has_naive ? (st.naive_spall ? "1" : "0") : "");
  table.cell(st.spall_mass.mean).cell(st.spall_velocity).cell(st.damage.mean);
  table.cell(st.damage.sd).cell(st.seconds).cell(col.wave.size());
  {
    const auto [pl, ph] = wilson(st.plane_spalls, st.n);
    const auto [el, eh] = wilson(st.ejections, st.n);
    const double nn = double(std::max<std::size_t>(1, st.n));
    table.cell(double(st.plane_spalls) / nn).cell(pl).cell(ph);
    table.cell(double(st.ejections) / nn).cell(el).cell(eh).cell(st.ejection_mass);
    table.cell(st.before_joint).cell(st.across_joint);
    table.cell(st.front.mean).cell(st.front.sd);
    table.cell(col.front.size() > 1 ? st.front.ci95 : NAN).cell(col.front.size());
    table.cell(st.naive_front).cell(st.front_diff).cell(st.front_diff_ci);
    table.cell(st.has_naive ? (st.naive_plane ? "1" : "0") : "");
    table.cell(st.has_naive ? (st.naive_ejection ? "1" : "0") : "");
    table.end_row();
  }
}

std::optional<std::vector<xdmf::Grid>>
write_case_group(h5::File& ens, const std::string& g, const StudyCase& sc,
                 const std::vector<Loaded>& rs, const std::vector<double>& indices,
                 const CaseColumns& col, const CaseStats& st, const Loaded& naive,
                 const std::vector<randomfields::EnsembleSummary>& hs) {
  const auto& ht = rs[0].history_time;
  // mid-plane speed fields: per node over realizations (same nodes in every realization)
  const std::size_t M = rs[0].mid_x.size(), F = rs[0].field_times.size();
  std::vector<double> fmean(F * M, 0.), fsd(F * M, 0.);
  bool same = true;
  for (const auto& l : rs) same = same && l.mid_speed.size() == F * M;
  if (same) {
    for (const auto& l : rs)
      for (std::size_t e = 0; e < F * M; ++e) fmean[e] += l.mid_speed[e] / double(rs.size());
    for (const auto& l : rs)
      for (std::size_t e = 0; e < F * M; ++e)
        fsd[e] += std::pow(l.mid_speed[e] - fmean[e], 2) /
                  double(std::max<std::size_t>(1, rs.size() - 1));
    for (auto& x : fsd) x = std::sqrt(x);
  }
  std::vector<double> ws, wse; // every realization, NaN where a fit failed
  for (const auto& l : rs) {
    ws.push_back(l.wave_speed);
    wse.push_back(l.fit_stderr);
  }
  const std::string each = " of each realization (in realization_index order)";
  ens.write(g + "/wave_speed_m_s", ws,
            {"m/s", "wave speed fitted to the tracers' first-motion times" + each +
                        "; NaN: no wave detected"});
  ens.write(g + "/realization_index", indices, {"1", "index of each realization loaded"});
  ens.write(g + "/wave_speed_fit_stderr_m_s", wse,
            {"m/s", "standard error of the wave-speed fit" + each});
  ens.write(g + "/spall", {col.spall.size()}, col.spall.data(),
            {"1", "spall by the connectivity criterion" + each + ": 1 yes, 0 no"});
  ens.write(g + "/spall_damage_plane", {col.plane.size()}, col.plane.data(),
            {"1", "spall by the damage-plane criterion" + each + ": 1 yes, 0 no"});
  ens.write(g + "/rear_ejection", {col.ejection.size()}, col.ejection.data(),
            {"1", "rear-face ejection at the last field time" + each + ": 1 yes, 0 no"});
  ens.write(g + "/spall_mass_kg", col.spall_mass,
            {"kg", "mass of the spalled pieces (connectivity criterion)" + each});
  ens.write(g + "/column_damage", col.damage,
            {"1", "mean damage of the column's nodes at the end" + each});
  ens.write(g + "/history_time_s", ht, {"s", "time of each history sample"});
  std::vector<double> hall;
  for (const auto& l : rs) hall.insert(hall.end(), l.history_vx.begin(), l.history_vx.end());
  ens.write(g + "/history_vx_m_s", {rs.size(), ht.size(), 4}, hall.data(),
            {"m/s", "x-velocity histories (realization, sample, probe); " + probe_columns});
  std::vector<double> hm, hc;
  for (const auto& s : hs) {
    hm.push_back(s.mean);
    hc.push_back(s.n > 1 ? s.ci95 : NAN);
  }
  ens.write(g + "/history_vx_mean_m_s", {ht.size(), 4}, hm.data(),
            {"m/s", "ensemble mean x-velocity (sample, probe); " + probe_columns});
  ens.write(g + "/history_vx_ci95_m_s", {ht.size(), 4}, hc.data(),
            {"m/s", "half-width of the 95 % confidence interval of the mean (Student t) "
                    "(sample, probe); " +
                        probe_columns});
  ens.write(g + "/field_times_s", rs[0].field_times, {"s", "time of each mid-plane field"});
  ens.write(g + "/midplane_reference_x_m", rs[0].mid_x,
            {"m", "reference x of each mid-plane node"});
  ens.write(g + "/midplane_reference_y_m", rs[0].mid_y,
            {"m", "reference y of each mid-plane node"});
  std::vector<double> xyz;
  for (std::size_t m = 0; m < M; ++m)
    xyz.insert(xyz.end(), {rs[0].mid_x[m], rs[0].mid_y[m], rs[0].mid_z});
  ens.write(g + "/midplane_reference_xyz_m", {M, 3}, xyz.data(),
            {"m", "reference position (x, y, z) of each mid-plane node (M, 3)"});
  ens.write(g + "/midplane_connectivity", {M}, xdmf::vertex_connectivity(M).data(),
            {"1", "XDMF Polyvertex connectivity: node index of each cell (0..M-1)"});
  if (same) {
    ens.write(g + "/midplane_speed_mean_m_s", {F, M}, fmean.data(),
              {"m/s", "ensemble mean speed of each mid-plane node (field time, node)"});
    ens.write(g + "/midplane_speed_sd_m_s", {F, M}, fsd.data(),
              {"m/s", "ensemble standard deviation of the speed (field time, node)"});
    // one dataset per field time as well: ParaView's XDMF3 reader takes no hyperslabs
    for (std::size_t f = 0; f < F; ++f) {
      const std::string at = " at field time " + std::to_string(f) +
                             " (a row of the (F, M) "
                             "dataset)";
      ens.write(g + "/midplane_speed_mean_m_s_t" + std::to_string(f), {M}, fmean.data() + f * M,
                {"m/s", "ensemble mean speed of each node" + at});
      ens.write(g + "/midplane_speed_sd_m_s_t" + std::to_string(f), {M}, fsd.data() + f * M,
                {"m/s", "ensemble standard deviation of the speed of each node" + at});
    }
  }
  const std::string r0 = " of realization " + std::to_string(long(indices[0]));
  ens.write(g + "/realization0_midplane_speed_m_s", {F, M}, rs[0].mid_speed.data(),
            {"m/s", "speed of each mid-plane node (field time, node)" + r0});
  ens.write(g + "/realization0_midplane_x_current_m", {F, M}, rs[0].mid_xc.data(),
            {"m", "current x of each mid-plane node (field time, node)" + r0});
  ens.write(g + "/realization0_midplane_y_current_m", {F, M}, rs[0].mid_yc.data(),
            {"m", "current y of each mid-plane node (field time, node)" + r0});
  for (const auto& [name, vals] : rs[0].fields) {
    const auto u = property_units(name);
    ens.write(g + "/realization0_midplane_" + name + u.suffix, vals,
              {u.units, name + " of each mid-plane node" + r0});
  }
  if (st.has_naive) {
    ens.write(g + "/naive/midplane_speed_m_s",
              {F, naive.mid_speed.size() / std::max<std::size_t>(1, F)}, naive.mid_speed.data(),
              {"m/s", "speed of each mid-plane node (field time, node) of the naive run "
                      "(every node at the mean properties)"});
    ens.write(g + "/naive/history_vx_m_s", {naive.history_time.size(), 4}, naive.history_vx.data(),
              {"m/s", "x-velocity histories of the naive run (sample, probe); " + probe_columns});
    ens.attribute(g + "/naive/midplane_speed_m_s", "wave_speed_m_s", naive.wave_speed);
  }
  ens.attribute(g + "/wave_speed_m_s", "label", sc.label);
  ens.attribute(g + "/wave_speed_m_s", "heterogeneity", sc.heterogeneity.describe());
  ens.attribute(g + "/wave_speed_m_s", "mean_sd_ci95",
                std::vector<double>{st.wave.mean, st.wave.sd, st.wave.ci95});
  ens.attribute(g + "/wave_speed_m_s", "paper_m_s", st.paper);
  if (same) {
    // one time series per case and speed (the cases of a study occupy the same column,
    // so one file each instead of overlapping blocks)
    std::vector<xdmf::Grid> grids;
    for (std::size_t f = 0; f < F; ++f) {
      std::string grid = "t";
      grid += std::to_string(f);
      const std::string t = "_" + grid;
      grids.push_back(
          {grid,
           {},
           {"ensemble.h5", g + "/midplane_reference_xyz_m", {M, 3}},
           {{"mean_speed", {"ensemble.h5", g + "/midplane_speed_mean_m_s" + t, {M}}},
            {"sd_speed", {"ensemble.h5", g + "/midplane_speed_sd_m_s" + t, {M}}}},
           rs[0].field_times[f],
           {"ensemble.h5", g + "/midplane_connectivity", {M}, xdmf::NumberType::int32}});
    }
    return grids;
  }
  return std::nullopt;
}

std::string case_json(const StudyCase& sc, double speed, const CaseStats& st,
                      const CaseColumns& col, const std::vector<Loaded>& rs) {
  return json_object({
      {"case", json_string(sc.name)},
      {"label", json_string(sc.label)},
      {"heterogeneity", json_string(sc.heterogeneity.describe())},
      {"impact_speed_m_s", json_number(speed)},
      {"realizations", std::to_string(st.n)},
      {"wave_speed_n", std::to_string(col.wave.size())},
      {"spall_damage_plane_fraction",
       json_number(double(st.plane_spalls) / double(std::max<std::size_t>(1, st.n)))},
      {"rear_ejection_fraction",
       json_number(double(st.ejections) / double(std::max<std::size_t>(1, st.n)))},
      {"wave_speed_before_joint_m_s", json_number(st.before_joint)},
      {"wave_speed_across_joint_m_s", json_number(st.across_joint)},
      {"wave_speed_mean_m_s", json_number(st.wave.mean)},
      {"bulk_front_speed_mean_m_s", json_number(st.front.mean)},
      {"bulk_front_speed_ci95_m_s", json_number(col.front.size() > 1 ? st.front.ci95 : NAN)},
      {"bulk_front_speed_n", std::to_string(col.front.size())},
      {"naive_bulk_front_speed_m_s", json_number(st.naive_front)},
      {"wave_speed_sd_m_s", json_number(st.wave.sd)},
      {"wave_speed_ci95_m_s", json_number(st.wave.n > 1 ? st.wave.ci95 : NAN)},
      {"naive_wave_speed_m_s", json_number(st.naive_wave)},
      {"difference_m_s", json_number(st.diff)},
      {"difference_ci95_m_s", json_number(st.diff_ci)},
      {"paper_wave_speed_m_s", json_number(st.paper)},
      {"spall_fraction", json_number(double(st.spalls) / double(std::max<std::size_t>(1, st.n)))},
      {"naive_spall", st.has_naive ? (st.naive_spall ? "true" : "false") : "null"},
      {"column_damage_mean", json_number(st.damage.mean)},
      {"seconds_per_realization", json_number(st.seconds)},
      {"state_hashes", json_array([&] {
         std::vector<std::string> h;
         for (const auto& l : rs) h.push_back(json_string(l.hash));
         return h;
       }())},
  });
}

FieldDifferences
field_differences(const std::vector<StudyCase>& cases, const std::vector<double>& speeds,
                  const std::map<std::pair<std::size_t, std::size_t>, Loaded>& first) {
  FieldDifferences out;
  std::ostringstream dcsv;
  dcsv << "impact_speed_m_s,case_a,case_b,max_abs_speed_difference_m_s,max_speed_m_s,"
          "relative_max_difference,rms_speed_difference_m_s\n"
       << std::setprecision(8);
  for (std::size_t v = 0; v < speeds.size(); ++v)
    for (std::size_t a = 0; a < cases.size(); ++a)
      for (std::size_t b = a + 1; b < cases.size(); ++b) {
        if (!first.count({a, v}) || !first.count({b, v})) continue;
        const auto& fa = first.at({a, v}).final_speed;
        const auto& fb = first.at({b, v}).final_speed;
        if (fa.size() != fb.size()) continue;
        double mx = 0., vmax = 0., ss = 0.;
        for (std::size_t i = 0; i < fa.size(); ++i) {
          const double d = std::abs(double(fa[i]) - double(fb[i]));
          mx = std::max(mx, d);
          vmax = std::max({vmax, double(fa[i]), double(fb[i])});
          ss += d * d;
        }
        const double rms = std::sqrt(ss / double(std::max<std::size_t>(1, fa.size())));
        dcsv << speeds[v] << "," << cases[a].name << "," << cases[b].name << "," << mx << ","
             << vmax << "," << mx / vmax << "," << rms << "\n";
        out.json_items.push_back(json_object({{"impact_speed_m_s", json_number(speeds[v])},
                                              {"case_a", json_string(cases[a].name)},
                                              {"case_b", json_string(cases[b].name)},
                                              {"max_abs_speed_difference_m_s", json_number(mx)},
                                              {"max_speed_m_s", json_number(vmax)},
                                              {"rms_speed_difference_m_s", json_number(rms)}}));
      }
  out.csv = dcsv.str();
  return out;
}

} // namespace periscale::workflows::detail

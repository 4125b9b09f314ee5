// The file of one finished realization of a study: written when the realization ends, read
// back by the gather (realization_file.h).
#include "realization_file.h"

#include "periscale/core/hdf5_io.h"
#include "periscale/workflows/app.h"

namespace periscale::workflows::detail {

using namespace periscale::peridynamics;

const std::string probe_columns =
    "probes: tracers at 1/4, 1/2, 3/4 of the column length and at its rear face";

PropertyUnits property_units(const std::string& property) {
  if (property == "density") return {"kg/m^3", "_kg_m3"};
  if (property == "critical_stretch") return {"1", ""};
  return {"Pa", "_Pa"}; // bulk_modulus, shear_modulus, yield_strength
}

void write_result(const std::string& path, const std::string& signature, const ImpactResult& r,
                  const MidplaneLayout& mid, const AppliedHeterogeneity& applied,
                  const std::vector<std::pair<std::string, std::vector<double>>>& mid_fields,
                  long realization, const std::string& parameters, std::uint64_t seed) {
  auto f = h5::File::create(path);
  // the ensemble seed; realization r's fields come from (seed, r, property), rng.h
  f.attribute("/", "seed", std::int64_t(seed));
  const std::uint64_t M = mid.node.size(), F = r.field_times.size();
  f.attribute("/", "signature", signature);
  f.attribute("/", "realization", std::int64_t(realization));
  f.attribute("/", "wave_speed_m_s", r.fit.speed);
  f.attribute("/", "wave_speed_fit_stderr_m_s", r.fit.stderr);
  f.attribute("/", "wave_speed_fit_points", std::int64_t(r.fit.points));
  f.attribute("/", "bulk_front_speed_m_s", r.section_fit.speed);
  f.attribute("/", "bulk_front_speed_stderr_m_s", r.section_fit.stderr);
  f.attribute("/", "spall", std::int64_t(r.spall.spalled));
  f.attribute("/", "spall_pieces", std::int64_t(r.spall.pieces));
  f.attribute("/", "spall_mass_kg", r.spall.mass);
  f.attribute("/", "spall_velocity_x_m_s", r.spall.velocity_x);
  f.attribute("/", "spall_damage_plane", std::int64_t(r.damage_plane.found));
  f.attribute("/", "spall_damage_plane_x_m", r.damage_plane.x);
  f.attribute("/", "spall_damage_plane_time_s", r.damage_plane_time);
  f.attribute("/", "rear_ejection_time_s", r.ejection_time);
  f.attribute("/", "rear_ejection_final_field",
              std::int64_t(!r.rear_ejection.empty() && r.rear_ejection.back().ejecting()));
  f.attribute("/", "rear_ejection_mass_fraction",
              r.rear_ejection.empty() ? NAN : r.rear_ejection.back().mass_fraction);
  f.attribute("/", "wave_speed_before_joint_m_s", r.fit_before_joint.speed);
  f.attribute("/", "wave_speed_across_joint_m_s", r.fit_across_joint.speed);
  f.attribute("/", "column_damage", r.column_damage);
  f.attribute("/", "steps", std::int64_t(r.steps));
  f.attribute("/", "dt_s", r.dt);
  f.attribute("/", "seconds", r.seconds);
  f.attribute("/", "energy_change", r.energy_change);
  f.attribute("/", "momentum_error", r.momentum_error);
  f.attribute("/", "state_hash", std::to_string(r.state_hash));
  f.attribute("/", "joint_half_bonds_broken", std::int64_t(applied.joint_half_bonds_broken));
  f.attribute("/", "git_revision", std::string(git_revision()));
  f.attribute("/", "parameters", parameters);
  for (const auto& s : applied.fields)
    f.attribute("/", "field_" + to_string(s.property) + "_mean_sd_min_max",
                std::vector<double>{s.mean, s.sd, s.min, s.max});
  f.write("/history_time", r.history_time, {"s", "time of each history sample"});
  f.write("/history_vx", {r.history_time.size(), 4}, r.history_vx.data(),
          {"m/s", "x-velocity of the centre-line tracers (samples, probe); " + probe_columns});
  f.write("/field_times", r.field_times, {"s", "time of each mid-plane field"});
  f.write("/midplane_speed", {F, M}, r.midplane_speed.data(),
          {"m/s", "speed of each mid-plane node (field time, node)"});
  f.write("/midplane_x_current", {F, M}, r.midplane_x.data(),
          {"m", "current x of each mid-plane node (field time, node)"});
  f.write("/midplane_y_current", {F, M}, r.midplane_y.data(),
          {"m", "current y of each mid-plane node (field time, node)"});
  f.write("/midplane_damage_final", {M}, r.final_damage_midplane.data(),
          {"1", "damage (fraction of initial bonds broken) of each mid-plane node at the end"});
  f.write("/midplane_reference_x", mid.x, {"m", "reference x of each mid-plane node"});
  f.write("/midplane_reference_y", mid.y, {"m", "reference y of each mid-plane node"});
  f.attribute("/", "midplane_z_m", mid.z);
  f.write("/midplane_body", {M}, mid.body.data(),
          {"1", "body id of each mid-plane node: 0 impactor, 1 column"});
  f.write("/final_speed", {r.final_speed.size()}, r.final_speed.data(),
          {"m/s", "speed of every node at the end, in node order"});
  for (const auto& [name, v] : mid_fields)
    f.write("/midplane_" + name, v,
            {property_units(name).units, name + " of each mid-plane node (this realization)"});
  f.commit();
}

Loaded load(const std::string& path) {
  const auto f = h5::File::open_read(path);
  Loaded l;
  l.wave_speed = f.double_attribute("/", "wave_speed_m_s");
  l.fit_stderr = f.double_attribute("/", "wave_speed_fit_stderr_m_s");
  l.bulk_front = f.double_attribute("/", "bulk_front_speed_m_s");
  l.bulk_front_stderr = f.double_attribute("/", "bulk_front_speed_stderr_m_s");
  l.spall = f.double_attribute("/", "spall") != 0.;
  l.spall_mass = f.double_attribute("/", "spall_mass_kg");
  l.spall_velocity = f.double_attribute("/", "spall_velocity_x_m_s");
  l.damage = f.double_attribute("/", "column_damage");
  l.seconds = f.double_attribute("/", "seconds");
  l.damage_plane = f.double_attribute("/", "spall_damage_plane") != 0.;
  l.ejection = f.double_attribute("/", "rear_ejection_final_field") != 0.;
  l.ejection_mass = f.double_attribute("/", "rear_ejection_mass_fraction");
  l.before_joint = f.double_attribute("/", "wave_speed_before_joint_m_s");
  l.across_joint = f.double_attribute("/", "wave_speed_across_joint_m_s");
  l.hash = f.string_attribute("/", "state_hash");
  l.revision = f.string_attribute("/", "git_revision");
  l.history_time = f.read_doubles("/history_time");
  l.history_vx = f.read_doubles("/history_vx");
  l.field_times = f.read_doubles("/field_times");
  l.mid_speed = f.read_floats("/midplane_speed");
  l.mid_xc = f.read_floats("/midplane_x_current");
  l.mid_yc = f.read_floats("/midplane_y_current");
  l.mid_x = f.read_doubles("/midplane_reference_x");
  l.mid_y = f.read_doubles("/midplane_reference_y");
  // files of an earlier build lack it (their mid-plane is then drawn at z = 0)
  l.mid_z = f.has_attribute("/", "midplane_z_m") ? f.double_attribute("/", "midplane_z_m") : 0.;
  l.final_speed = f.read_floats("/final_speed");
  for (const char* p :
       {"density", "bulk_modulus", "yield_strength", "critical_stretch", "shear_modulus"})
    if (f.exists(std::string("/midplane_") + p))
      l.fields[p] = f.read_doubles(std::string("/midplane_") + p);
  return l;
}

} // namespace periscale::workflows::detail

// The impact run's measurements in its checkpoint: written with the state every
// checkpoint_interval steps, read back on resume (the run then ends bit-identical to an
// uninterrupted one). Each dataset says its unit and layout.
#include "impact_recorder.h"

#include "periscale/core/hdf5_io.h"

namespace periscale::peridynamics::detail {

namespace {
std::vector<double> as_doubles(const std::vector<float>& v) {
  return {v.begin(), v.end()};
}
std::vector<float> as_floats(const std::vector<double>& v) {
  return {v.begin(), v.end()};
}
} // namespace

void ImpactRecorder::save(h5::File& f) const {
  const ImpactResult& r = r_;
  f.write("/run/tracer_times", r.tracers.times(), {"s", "time of each tracer sample"});
  f.write("/run/tracer_data", r.tracers.raw(),
          {"m, m/s, m/s, m/s", "per tracer sample, per centre-line tracer: x, v_x, "
                               "|v_perp|, |v| (flattened)"});
  f.write("/run/section_arrival_times", r.section_arrivals.times(),
          {"s", "bulk-front arrival time at each cross-section (NaN: not yet)"});
  f.write("/run/history_time", r.history_time, {"s", "time of each history sample"});
  f.write("/run/history_vx", r.history_vx,
          {"m/s", "per history sample: x-velocity of the centre-line tracers at 1/4, 1/2, "
                  "3/4 of the column and at its rear face (flattened)"});
  f.write("/run/field_times", r.field_times, {"s", "time of each mid-plane field"});
  f.write("/run/midplane_speed", as_doubles(r.midplane_speed),
          {"m/s", "per field time, per mid-plane node: speed (flattened)"});
  f.write("/run/midplane_x", as_doubles(r.midplane_x),
          {"m", "per field time, per mid-plane node: current x (flattened)"});
  f.write("/run/midplane_y", as_doubles(r.midplane_y),
          {"m", "per field time, per mid-plane node: current y (flattened)"});
  std::vector<double> ej;
  for (const auto& e : r.rear_ejection)
    ej.insert(ej.end(), {e.time, e.bulk_speed, e.mass_fraction, e.mean_speed});
  f.write("/run/rear_ejection", ej,
          {"s, m/s, 1, m/s", "per field time: time, bulk speed, mass fraction ejected "
                             "from the rear face, mean speed of the ejecta (flattened)"});
  f.write("/run/energy_samples", r.energy_samples,
          {"s, J, J, J, J, kg m/s, kg m/s, kg m/s",
           "per sample: time, kinetic, elastic, contact, total energy, momentum x, y, z "
           "(flattened)"});
  f.attribute("/", "initial_energy_J", r.initial_energy);
  f.attribute("/", "damage_plane_time_s", r.damage_plane_time);
  f.attribute("/", "ejection_time_s", r.ejection_time);
}

void ImpactRecorder::load(const h5::File& f, const ImpactControl& ctl) {
  ImpactResult l = r_; // read into a copy: a damaged file leaves the result as it was
  l.tracers.restore(f.read_doubles("/run/tracer_times"), f.read_doubles("/run/tracer_data"));
  l.section_arrivals.restore(f.read_doubles("/run/section_arrival_times"));
  l.history_time = f.read_doubles("/run/history_time");
  l.history_vx = f.read_doubles("/run/history_vx");
  l.field_times = f.read_doubles("/run/field_times");
  l.midplane_speed = as_floats(f.read_doubles("/run/midplane_speed"));
  l.midplane_x = as_floats(f.read_doubles("/run/midplane_x"));
  l.midplane_y = as_floats(f.read_doubles("/run/midplane_y"));
  const auto ej = f.read_doubles("/run/rear_ejection");
  l.rear_ejection.clear();
  for (std::size_t k = 0; k + 4 <= ej.size(); k += 4)
    l.rear_ejection.push_back({ej[k], ej[k + 1], ej[k + 2], ej[k + 3]});
  l.energy_samples = f.read_doubles("/run/energy_samples");
  l.initial_energy = f.double_attribute("/", "initial_energy_J");
  l.damage_plane_time = f.double_attribute("/", "damage_plane_time_s");
  l.ejection_time = f.double_attribute("/", "ejection_time_s");
  if (ctl.load_extra) ctl.load_extra(f);
  r_ = std::move(l);
}

} // namespace periscale::peridynamics::detail

#pragma once
// Internal to periscale_stochastic: the file of one finished realization of a study
// (realizations/<case>_v<speed>_r<k>.h5, naive/<case>_v<speed>.h5; docs/outputs.md), written
// when the realization ends and read back by the gather.
#include "periscale/workflows/study.h"

#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace periscale::workflows::detail {

// The four centre-line probes of every x-velocity history, in column order.
extern const std::string probe_columns;

// Units of a node-property field, and the suffix its name carries in ensemble.h5.
struct PropertyUnits {
  std::string units, suffix;
};
PropertyUnits property_units(const std::string& property);

// Writes one realization's measurements (attributes) and fields (datasets) to `path`.
void write_result(const std::string& path, const std::string& signature,
                  const peridynamics::ImpactResult& r, const peridynamics::MidplaneLayout& mid,
                  const peridynamics::AppliedHeterogeneity& applied,
                  const std::vector<std::pair<std::string, std::vector<double>>>& mid_fields,
                  long realization, const std::string& parameters, std::uint64_t seed);

// What the gather reads back of a realization file.
struct Loaded {
  double wave_speed = NAN, fit_stderr = NAN, bulk_front = NAN, bulk_front_stderr = NAN,
         spall_mass = 0., spall_velocity = NAN, damage = 0., seconds = 0., before_joint = NAN,
         across_joint = NAN, ejection_mass = NAN, mid_z = 0.;
  bool spall = false, damage_plane = false, ejection = false;
  std::string hash, revision;
  std::vector<double> history_time, history_vx, field_times, mid_x, mid_y;
  std::vector<float> mid_speed, final_speed, mid_xc, mid_yc;
  std::map<std::string, std::vector<double>> fields;
};

Loaded load(const std::string& path);

} // namespace periscale::workflows::detail

#pragma once
// Internal to periscale_stochastic: the statistics of one case at one impact speed from its
// loaded realizations and its naive run, pure (no files, no MPI): the gather reads the files,
// calls these and writes what they return.
#include "periscale/randomfields/statistics.h"

#include "realization_file.h"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace periscale::workflows::detail {

// Per-realization columns, in the order the realizations were loaded.
struct CaseColumns {
  std::vector<double> wave;       // first-motion wave speeds, failed fits left out
  std::vector<double> front;      // bulk-front speeds, failed fits left out
  std::vector<double> damage;     // column damage
  std::vector<double> spall_mass; // [kg]
  std::vector<std::uint8_t> spall, plane, ejection; // the three spall criteria
};
CaseColumns case_columns(const std::vector<Loaded>& realizations);

struct CaseStats {
  std::size_t n = 0, spalls = 0, plane_spalls = 0, ejections = 0;
  double before_joint = NAN, across_joint = NAN, ejection_mass = NAN;
  randomfields::EnsembleSummary wave, damage, spall_mass;
  // bulk front (SectionArrivals): ensemble summary, naive run, difference and its 95 % CI
  randomfields::EnsembleSummary front{NAN, NAN, NAN, NAN, 0};
  double naive_front = NAN, front_diff = NAN, front_diff_ci = NAN;
  double naive_wave = NAN, naive_stderr = NAN, paper = NAN, seconds = 0.;
  bool naive_spall = false, naive_plane = false, naive_ejection = false, has_naive = false;
  double diff = NAN, diff_ci = NAN, spall_velocity = NAN;
};

// naive: the naive-averaging run (Strategy 2), or the first realization of a deterministic
// case, or null (none); paper: the paper's value of the case (NaN where it gives none).
CaseStats case_statistics(const std::vector<Loaded>& realizations, const CaseColumns& columns,
                          const Loaded* naive, double paper);

} // namespace periscale::workflows::detail

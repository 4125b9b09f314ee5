// The measurements of waves (measurements.h): tracers and their first-motion wave speed, the
// cross-sections' bulk front, the Hugoniot impedance match (eq. (34)); fragments.cc: spall.
#include "periscale/peridynamics/measurements.h"

#include "periscale/core/errors.h"
#include "periscale/peridynamics/bond_models.h"

#include "measurements_detail.h"

#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <numeric>
#include <stdexcept>

namespace periscale::peridynamics {

Tracers::Tracers(const System& s, std::vector<std::size_t> nodes) : nodes_(std::move(nodes)) {
  for (auto i : nodes_) {
    if (i >= s.size()) throw std::out_of_range("Tracers: node " + std::to_string(i));
    x0_.push_back(s.reference_position(i)[0]);
  }
}

void Tracers::record(const System& s) {
  t_.push_back(s.time());
  for (auto i : nodes_) { // (shared nodes: held by every rank, System::share_nodes)
    const auto x = s.position(i), v = s.velocity(i);
    const double vp = std::sqrt(v[1] * v[1] + v[2] * v[2]);
    data_.push_back(x[0]);
    data_.push_back(v[0]);
    data_.push_back(vp);
    data_.push_back(std::sqrt(v[0] * v[0] + vp * vp));
  }
}

double Tracers::arrival_time(std::size_t q, double threshold) const {
  for (std::size_t n = 0; n < t_.size(); ++n)
    if (speed(n, q) > threshold) return t_[n];
  return NAN;
}

WaveSpeedFit fit_wave_speed(const Tracers& tr, double threshold, double x_from, double x_to) {
  std::vector<double> x, t;
  for (std::size_t q = 0; q < tr.nodes().size(); ++q) {
    x.push_back(tr.reference_x(q));
    t.push_back(tr.arrival_time(q, threshold));
  }
  // an arrival is the first sample above the threshold: it is known to one sampling interval
  double resolution = 0.;
  const auto& ts = tr.times();
  for (std::size_t n = 1; n < ts.size(); ++n) resolution = std::max(resolution, ts[n] - ts[n - 1]);
  return fit_arrivals(x, t, x_from, x_to, resolution);
}

WaveSpeedFit fit_arrivals(const std::vector<double>& xs, const std::vector<double>& ts,
                          double x_from, double x_to, double time_resolution) {
  WaveSpeedFit f;
  for (std::size_t q = 0; q < xs.size() && q < ts.size(); ++q) {
    const double x = xs[q], t = ts[q];
    if (x < x_from || x > x_to || !std::isfinite(t)) continue;
    f.x.push_back(x);
    f.t.push_back(t);
  }
  f.points = f.x.size();
  if (f.points < 3) return f;
  const double n = double(f.points);
  const double mt = std::accumulate(f.t.begin(), f.t.end(), 0.) / n;
  const double mx = std::accumulate(f.x.begin(), f.x.end(), 0.) / n;
  double stt = 0., stx = 0.;
  for (std::size_t i = 0; i < f.points; ++i) {
    stt += (f.t[i] - mt) * (f.t[i] - mt);
    stx += (f.t[i] - mt) * (f.x[i] - mx);
  }
  if (stt <= 0) return f;
  const double slope = stx / stt, intercept = mx - slope * mt;
  double ss = 0.;
  for (std::size_t i = 0; i < f.points; ++i) {
    const double r = f.x[i] - intercept - slope * f.t[i];
    ss += r * r;
  }
  const double se = std::sqrt(ss / (n - 2.) / stt);
  f.slope = slope;
  f.detected = slope > 0. && slope > 3. * se;
  // Each arrival lies anywhere within one sampling interval D before its sample (uniform: SD
  // D / sqrt(12)); through the fit that gives the slope an SD of slope * D / sqrt(12 stt),
  // added in quadrature to the residuals' error. On a lattice the arrivals can fall exactly on
  // a line (residuals ~ 1e-13 m/s), which says nothing about the resolution
  // (test WaveSpeedFit.StandardErrorIncludesTheSamplingInterval).
  const double se_sampling = std::abs(slope) * time_resolution / std::sqrt(12. * stt);
  if (f.detected) f.speed = slope, f.intercept = intercept, f.stderr = std::hypot(se, se_sampling);
  return f;
}

// Per slab of `body`: mass and x-momentum of the active nodes, summed by the slab's owner
// (slab-granular ownership; the caller reduces), for the slabs whose want[ix] is NaN (every
// slab when want is null).
void detail::section_sums(const System& s, int body, const std::vector<double>* want, double* m,
                          double* mv) {
  const auto& b = s.bodies().at(std::size_t(body));
  const std::size_t nx = b.n[0], slab = b.n[1] * b.n[2];
  std::fill(m, m + nx, 0.);
  std::fill(mv, mv + nx, 0.);
  const auto own = s.owned_nodes();
  for (std::size_t ix = 0; ix < nx; ++ix) {
    if (want && !std::isnan((*want)[ix])) continue;
    const std::size_t i0 = b.first + ix * slab;
    if (i0 < own[0] || i0 >= own[1]) continue;
    for (std::size_t q = 0; q < slab; ++q) {
      const std::size_t i = i0 + q;
      if (!s.active(i)) continue;
      m[ix] += s.node_mass(i);
      mv[ix] += s.node_mass(i) * s.vx[s.kinematic_slot(i)];
    }
  }
}

std::vector<double> section_velocity_x(const System& s, int body) {
  const std::size_t nx = s.bodies().at(std::size_t(body)).n[0];
  std::vector<double> acc(2 * nx), v(nx);
  detail::section_sums(s, body, nullptr, acc.data(), acc.data() + nx);
  s.domain().sum_of_exclusive(acc.data(), acc.size()); // the other ranks add exact zeros
  for (std::size_t ix = 0; ix < nx; ++ix) v[ix] = acc[ix] > 0. ? acc[nx + ix] / acc[ix] : NAN;
  return v;
}

SectionArrivals::SectionArrivals(const System& s, int body, double threshold)
    : body_(body), threshold_(threshold) {
  const auto& b = s.bodies().at(std::size_t(body));
  for (std::size_t ix = 0; ix < b.n[0]; ++ix)
    x0_.push_back(b.origin[0] + double(ix) * s.options().spacing);
  t_.assign(b.n[0], NAN);
}

void SectionArrivals::record(const System& s) {
  const std::size_t nx = t_.size();
  // every rank holds the same t_, so all skip the same slabs and agree on the reduction
  if (std::none_of(t_.begin(), t_.end(), [](double t) { return std::isnan(t); })) return;
  std::vector<double> acc(2 * nx);
  detail::section_sums(s, body_, &t_, acc.data(), acc.data() + nx);
  s.domain().sum_of_exclusive(acc.data(), acc.size()); // one owner per slab
  for (std::size_t ix = 0; ix < nx; ++ix)
    if (std::isnan(t_[ix]) && acc[ix] > 0. && acc[nx + ix] / acc[ix] > threshold_)
      t_[ix] = s.time();
}

Hugoniot westerly_granite_hugoniot() {
  return {2627., 2100., 1.63};
}
Hugoniot steel_4340_hugoniot() {
  return {7850., 4578., 1.33};
}

double impedance_match_particle_speed(const Hugoniot& imp, const Hugoniot& tgt, double V) {
  require_in_range("impact/speed", V, 0., 1e5, true);
  auto mismatch = [&](double u) {
    const double pt = tgt.density * (tgt.c0 + tgt.s * u) * u;
    const double w = V - u;
    const double pi = imp.density * (imp.c0 + imp.s * w) * w;
    return pt - pi; // increasing in u
  };
  double lo = 0., hi = V;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (mismatch(mid) > 0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

} // namespace periscale::peridynamics

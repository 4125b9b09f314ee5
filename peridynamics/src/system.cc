#include "periscale/peridynamics/system.h"

#include "periscale/randomfields/errors.h"
#include "periscale/randomfields/hdf5_io.h"
#include "periscale/randomfields/rng.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace periscale::peridynamics {

namespace {
constexpr std::uint8_t intact = 0, broken = 1, absent = 2;
constexpr double inf = std::numeric_limits<double>::infinity();

template <class E>
E from_string(const std::string& s, std::initializer_list<E> all, const std::string& param,
              const std::string& allowed) {
  for (E e : all)
    if (to_string(e) == s) return e;
  throw InvalidParameter(param, s, allowed);
}
} // namespace

std::string to_string(PartialVolume p) {
  return p == PartialVolume::none ? "none" : "linear";
}
std::string to_string(SurfaceCorrection s) {
  return s == SurfaceCorrection::none ? "none" : "energy";
}
std::string to_string(StiffnessRule r) {
  return r == StiffnessRule::harmonic     ? "harmonic"
         : r == StiffnessRule::arithmetic ? "arithmetic"
                                          : "geometric";
}
std::string to_string(StrengthRule r) {
  return r == StrengthRule::minimum ? "minimum" : "arithmetic";
}
PartialVolume partial_volume_from_string(const std::string& s) {
  return from_string(s, {PartialVolume::none, PartialVolume::linear},
                     "discretization/partial_volume", "none|linear");
}
SurfaceCorrection surface_correction_from_string(const std::string& s) {
  return from_string(s, {SurfaceCorrection::none, SurfaceCorrection::energy},
                     "discretization/surface_correction", "none|energy");
}
StiffnessRule stiffness_rule_from_string(const std::string& s) {
  return from_string(s,
                     {StiffnessRule::harmonic, StiffnessRule::arithmetic, StiffnessRule::geometric},
                     "bond_rules/stiffness", "harmonic|arithmetic|geometric");
}
StrengthRule strength_rule_from_string(const std::string& s) {
  return from_string(s, {StrengthRule::minimum, StrengthRule::arithmetic}, "bond_rules/strength",
                     "minimum|arithmetic");
}

void SolverOptions::validate() const {
  require_in_range("discretization/spacing", spacing, 0., inf, true, true);
  require_in_range("discretization/horizon_factor", horizon_factor, 1., 20., false, false);
  require_in_range("solver/safety_factor", safety_factor, 0., 1., true, false);
  require_in_range("contact/distance_factor", contact.distance_factor, 0., 1., true, false);
  require_in_range("contact/max_distance_factor", contact.max_distance_factor, 0., 3., true);
  require_in_range("contact/contact_factor", contact.contact_factor, 0., 1e3);
  require_in_range("contact/skin_factor", contact.skin_factor, 0., 2., true);
  require_in_range("solver/max_speed", max_speed, 0., inf, true, true);
}

Stencil make_stencil(double h, double m, PartialVolume pv) {
  Stencil s;
  const int R = static_cast<int>(std::floor(m + 1e-12));
  const double delta = m * h;
  for (int i = -R; i <= R; ++i)
    for (int j = -R; j <= R; ++j)
      for (int k = -R; k <= R; ++k) {
        const double r = std::sqrt(double(i * i + j * j + k * k)) * h;
        if ((i == 0 && j == 0 && k == 0) || r > delta * (1 + 1e-12)) continue;
        s.offset.push_back({i, j, k});
        s.length.push_back(r);
        // Partial volume (linear, Parks et al. 2008): the fraction of node j's cell inside
        // the horizon, approximated along the bond.
        double beta = 1.;
        if (pv == PartialVolume::linear && r > delta - 0.5 * h) beta = (delta + 0.5 * h - r) / h;
        s.volume_factor.push_back(beta);
      }
  return s;
}

System::System(const std::vector<BodySpec>& specs, const SolverOptions& opt) : opt_(opt) {
  opt_.validate();
  if (specs.empty()) throw InvalidParameter("geometry/bodies", "0", ">= 1 body");
  const double h = opt_.spacing;
  delta_ = opt_.horizon_factor * h;
  volume_ = h * h * h;
  stencil_ = make_stencil(h, opt_.horizon_factor, opt_.partial_volume);
  const std::size_t K = stencil_.size();
  std::size_t total = 0;
  for (const auto& s : specs) {
    s.material.validate(s.name);
    BodyLattice b;
    b.name = s.name;
    b.material = s.material;
    b.first = total;
    for (int a = 0; a < 3; ++a) {
      require_in_range(s.name + "/size", s.size[a], h, inf, false, true);
      b.n[a] = static_cast<std::size_t>(std::llround(s.size[a] / h));
      b.origin[a] = s.corner[a] + 0.5 * h;
    }
    for (const auto& o : stencil_.offset)
      b.linear_offset.push_back(
          (std::int64_t(o[0]) * std::int64_t(b.n[1]) + o[1]) * std::int64_t(b.n[2]) + o[2]);
    total += b.size();
    bodies_.push_back(b);
  }
  // Bodies must not overlap (their boxes, with a tolerance of a hundredth of a spacing).
  for (std::size_t a = 0; a < specs.size(); ++a)
    for (std::size_t c = a + 1; c < specs.size(); ++c) {
      bool overlap = true;
      for (int d = 0; d < 3; ++d) {
        const double lo = std::max(specs[a].corner[d], specs[c].corner[d]);
        const double hi =
            std::min(specs[a].corner[d] + specs[a].size[d], specs[c].corner[d] + specs[c].size[d]);
        if (hi - lo <= 0.01 * h) overlap = false;
      }
      if (overlap)
        throw InvalidParameter("geometry/" + specs[c].name + "/corner", "overlaps " + specs[a].name,
                               "bodies whose boxes do not overlap");
    }
  if (total * K > std::size_t(std::numeric_limits<std::uint32_t>::max()) * 4)
    throw InvalidParameter("discretization/spacing", format_double(h), "a coarser lattice",
                           "too many bonds");
  auto resize = [&](std::vector<double>& v) { v.assign(total, 0.); };
  for (auto* v : {&px, &py, &pz, &vx, &vy, &vz, &ax, &ay, &az, &rx, &ry, &rz, &density,
                  &bulk_modulus, &yield_strength, &critical_stretch})
    resize(*v);
  active_.assign(total, 1);
  if (bodies_.size() > 255)
    throw InvalidParameter("geometry/bodies", std::to_string(bodies_.size()), "<= 255 bodies");
  node_body_.assign(total, 0);
  lattice_ijk_.assign(3 * total, 0);
  bond_state.assign(total * K, intact);
  for (std::size_t bi = 0; bi < bodies_.size(); ++bi) {
    const auto& b = bodies_[bi];
    const auto& s = specs[bi];
    for (std::size_t i = 0; i < b.n[0]; ++i)
      for (std::size_t j = 0; j < b.n[1]; ++j)
        for (std::size_t k = 0; k < b.n[2]; ++k) {
          const std::size_t q = b.first + (i * b.n[1] + j) * b.n[2] + k;
          node_body_[q] = std::uint8_t(bi);
          lattice_ijk_[3 * q] = int(i);
          lattice_ijk_[3 * q + 1] = int(j);
          lattice_ijk_[3 * q + 2] = int(k);
          rx[q] = px[q] = b.origin[0] + i * h;
          ry[q] = py[q] = b.origin[1] + j * h;
          rz[q] = pz[q] = b.origin[2] + k * h;
          vx[q] = s.velocity[0];
          vy[q] = s.velocity[1];
          vz[q] = s.velocity[2];
          density[q] = s.material.density;
          bulk_modulus[q] = s.material.bulk_modulus;
          yield_strength[q] = s.material.yield_strength;
          critical_stretch[q] = s.material.critical_stretch;
          for (std::size_t m = 0; m < K; ++m) {
            const auto& o = stencil_.offset[m];
            const long ii = long(i) + o[0], jj = long(j) + o[1], kk = long(k) + o[2];
            if (ii < 0 || jj < 0 || kk < 0 || ii >= long(b.n[0]) || jj >= long(b.n[1]) ||
                kk >= long(b.n[2]))
              bond_state[slot(q, m)] = absent;
          }
        }
  }
}

int System::body_of(std::size_t i) const {
  for (std::size_t b = 0; b < bodies_.size(); ++b)
    if (i >= bodies_[b].first && i < bodies_[b].first + bodies_[b].size()) return int(b);
  return -1;
}

void System::perturb_reference_positions(double a, std::uint64_t seed, int body) {
  require_in_range("heterogeneity/node_perturbation", a, 0., 0.5);
  if (finalized_) throw std::logic_error("perturb_reference_positions after finalize()");
  const double amp = a * opt_.spacing;
  for (std::size_t i = 0; i < size(); ++i) {
    if (body >= 0 && body_of(i) != body) continue;
    randomfields::Xoshiro256pp g(randomfields::stream_key(seed, 0x50455254ull, i));
    rx[i] += amp * (2. * g.uniform_open() - 1.);
    ry[i] += amp * (2. * g.uniform_open() - 1.);
    rz[i] += amp * (2. * g.uniform_open() - 1.);
    max_perturbation_ = std::max(max_perturbation_, std::sqrt(3.) * amp); // |offset| bound
    px[i] = rx[i];
    py[i] = ry[i];
    pz[i] = rz[i];
  }
  perturbed_ = a > 0.;
}

void System::remove_node(std::size_t i) {
  if (finalized_) throw std::logic_error("remove_node after finalize()");
  const std::size_t K = stencil_.size();
  const BodyLattice& b = bodies_[body_of(i)];
  active_[i] = 0;
  for (std::size_t k = 0; k < K; ++k) {
    if (bond_state[slot(i, k)] == absent) continue;
    bond_state[slot(i, k)] = absent;
    const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
    // the reverse bond j -> i has the opposite offset
    for (std::size_t m = 0; m < K; ++m)
      if (b.linear_offset[m] == -b.linear_offset[k]) bond_state[slot(j, m)] = absent;
  }
  vx[i] = vy[i] = vz[i] = 0.;
}

std::size_t System::break_bonds_crossing_plane(const std::array<double, 3>& p,
                                               const std::array<double, 3>& n) {
  return break_bonds_through_slab(p, n, 0.);
}

std::size_t System::break_bonds_through_slab(const std::array<double, 3>& p,
                                             const std::array<double, 3>& normal, double thickness,
                                             int body) {
  if (finalized_) throw std::logic_error("break_bonds_through_slab after finalize()");
  require_in_range("joint/thickness", thickness, 0., INFINITY);
  const double nn =
      std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
  if (!(nn > 0)) throw InvalidParameter("joint/normal", "0", "a nonzero vector");
  // distances matter only for a slab; the plane test needs just the sign (unscaled normal)
  const double scale = thickness > 0. ? 1. / nn : 1.;
  const std::array<double, 3> n{normal[0] * scale, normal[1] * scale, normal[2] * scale};
  const double half = 0.5 * thickness;
  const std::size_t K = stencil_.size();
  std::size_t count = 0;
  for (std::size_t bi = 0; bi < bodies_.size(); ++bi) {
    if (body >= 0 && int(bi) != body) continue;
    const auto& b = bodies_[bi];
    for (std::size_t i = b.first; i < b.first + b.size(); ++i)
      for (std::size_t k = 0; k < K; ++k) {
        if (bond_state[slot(i, k)] != intact) continue;
        const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
        const double si = (rx[i] - p[0]) * n[0] + (ry[i] - p[1]) * n[1] + (rz[i] - p[2]) * n[2];
        const double sj = (rx[j] - p[0]) * n[0] + (ry[j] - p[1]) * n[1] + (rz[j] - p[2]) * n[2];
        // thickness 0: the plane test of break_bonds_crossing_plane (s < 0 is one side)
        const bool same_side = half > 0 ? (si >= half && sj >= half) || (si <= -half && sj <= -half)
                                        : (si < 0) == (sj < 0);
        if (!same_side) {
          bond_state[slot(i, k)] = broken;
          ++count;
        }
      }
  }
  return count;
}

double System::pair_stiffness(double ci, double cj) const {
  switch (opt_.stiffness_rule) {
  case StiffnessRule::harmonic:
    return 2. * ci * cj / (ci + cj);
  case StiffnessRule::arithmetic:
    return 0.5 * (ci + cj);
  case StiffnessRule::geometric:
    return std::sqrt(ci * cj);
  }
  return 0.;
}

double System::pair_strength(double a, double b, StrengthRule r) const {
  return r == StrengthRule::minimum ? std::min(a, b) : 0.5 * (a + b);
}

double System::bond_reference_length(std::size_t i, std::size_t k) const {
  return perturbed_ ? bond_length_[slot(i, k)] : stencil_.length[k];
}

void System::set_time_step(double dt) {
  if (!finalized_ || step_ != 0)
    throw std::logic_error("set_time_step: after finalize(), before step()");
  if (!(dt > 0.) || dt > dt_stable_)
    throw InvalidParameter("solver/time_step", format_double(dt),
                           "(0, " + format_double(dt_stable_) + "] s (the stable step)");
  dt_ = dt;
}

void System::finalize() {
  const std::size_t N = size(), K = stencil_.size();
  // Every property must be valid at every node: the first bad one is named.
  for (std::size_t i = 0; i < N; ++i) {
    if (!active_[i]) continue;
    const std::string who = bodies_[body_of(i)].name;
    auto check = [&](const char* what, double v) {
      if (!(v > 0.) || !std::isfinite(v))
        throw InvalidParameter(who + "/" + what, format_double(v), "(0, inf)",
                               "node " + std::to_string(i));
    };
    check("density", density[i]);
    check("bulk_modulus", bulk_modulus[i]);
    check("yield_strength", yield_strength[i]);
    check("critical_stretch", critical_stretch[i]);
  }
  inv_density_.resize(N);
  micromodulus_.resize(N);
  for (std::size_t i = 0; i < N; ++i) {
    inv_density_[i] = 1. / density[i];
    micromodulus_[i] = micromodulus(bulk_modulus[i], delta_);
  }
  if (perturbed_) {
    bond_length_.assign(N * K, 0.);
    for_each_present_bond([&](std::size_t i, std::size_t k, std::size_t j) {
      const double dx = rx[j] - rx[i], dy = ry[j] - ry[i], dz = rz[j] - rz[i];
      bond_length_[slot(i, k)] = std::sqrt(dx * dx + dy * dy + dz * dz);
    });
  }
  // Surface correction (energy method, one isotropic dilatation): node factor
  // g_i = W_bulk / W_i with W_i = sum over its bonds of beta_k r0; bond factor (g_i + g_j)/2.
  surface_factor_.assign(N, 1.);
  if (opt_.surface_correction == SurfaceCorrection::energy) {
    double bulk = 0.;
    for (std::size_t k = 0; k < K; ++k) bulk += stencil_.volume_factor[k] * stencil_.length[k];
    for (std::size_t i = 0; i < N; ++i) {
      double w = 0.;
      for (std::size_t k = 0; k < K; ++k)
        if (bond_state[slot(i, k)] != absent)
          w += stencil_.volume_factor[k] * bond_reference_length(i, k);
      surface_factor_[i] = w > 0 ? bulk / w : 1.;
    }
  }
  // Uniform bodies (one material, no surface correction) use constants in the force loop.
  uniform_ = opt_.surface_correction == SurfaceCorrection::none;
  for (const auto& b : bodies_)
    for (std::size_t i = b.first; i < b.first + b.size() && uniform_; ++i)
      if (bulk_modulus[i] != b.material.bulk_modulus ||
          critical_stretch[i] != b.material.critical_stretch ||
          yield_strength[i] != b.material.yield_strength)
        uniform_ = false;
  if (!uniform_) {
    bond_c_.assign(N * K, 0.);
    bond_sy_.assign(N * K, 0.);
    for_each_present_bond([&](std::size_t i, std::size_t k, std::size_t j) {
      const double c = pair_stiffness(micromodulus_[i], micromodulus_[j]);
      const double g = 0.5 * (surface_factor_[i] + surface_factor_[j]);
      bond_c_[slot(i, k)] = c * g * stencil_.volume_factor[k] * volume_;
      const double Kij = c * M_PI * std::pow(delta_, 4) / 18.;
      const double Y = pair_strength(yield_strength[i], yield_strength[j], opt_.yield_rule);
      bond_sy_[slot(i, k)] = yield_stretch(Kij, Y);
    });
  }
  if (opt_.bond_model == BondModel::microplastic) plastic_stretch.assign(N * K, 0.);
  // reaction buffers of the half-bond kernel: one per slab distance 1..max |offset_x|
  reaction_slabs_ = 0;
  for (const auto& o : stencil_.offset)
    if (o[0] > 0) reaction_slabs_ = std::max(reaction_slabs_, std::size_t(o[0]));
  reaction_.assign(reaction_slabs_ * 3 * N, 0.);
  // Stable time step, Silling & Askari (2005) eq. (31) (1D linearized analysis):
  // dt_i = sqrt(2 rho_i / sum_j V_j C_ij), C_ij = c_ij / |xi_ij| over node i's actual bonds.
  const auto dts = node_stable_time_steps();
  dt_stable_ = inf;
  for (std::size_t i = 0; i < N; ++i)
    if (active_[i]) dt_stable_ = std::min(dt_stable_, dts[i]);
  dt_ = opt_.safety_factor * dt_stable_;
  finalized_ = true;
  if (opt_.contact.enabled) build_contact_list();
  compute_forces();
}

std::vector<double> System::node_stable_time_steps() const {
  const std::size_t N = size();
  std::vector<double> sum(N, 0.), dt(N, inf);
  for_each_present_bond([&](std::size_t i, std::size_t k, std::size_t j) {
    const double c = pair_stiffness(micromodulus_[i], micromodulus_[j]) * 0.5 *
                     (surface_factor_[i] + surface_factor_[j]);
    sum[i] += stencil_.volume_factor[k] * volume_ * c / bond_reference_length(i, k);
  });
  for (std::size_t i = 0; i < N; ++i)
    if (active_[i] && sum[i] > 0) dt[i] = std::sqrt(2. * density[i] / sum[i]);
  return dt;
}

std::size_t System::half_bonds() const {
  std::size_t n = 0;
  for (auto s : bond_state) n += (s != absent);
  return n;
}

// ---------------------------------------------------------------------------------------------
// Bond force loop over the fixed stencil. Layout: positions px/py/pz[N]; per-bond arrays are
// per-offset rows, bond_state[k * N + i], so that for one stencil offset k a lattice row of nodes
// slab (ix, all iy, all iz) and its neighbours' slab are both contiguous: the inner loop
// runs over nodes with unit stride and no index lists, and vectorizes (branch-free, masked).
// Each node's force is the sum over k in ascending order: deterministic for any thread count.
template <BondModel M, bool Uniform, bool Perturbed, bool Contact>
void System::bond_kernel(const BodyLattice& b) {
  const std::size_t K = stencil_.size(), N = size();
  const std::size_t nx = b.n[0], ny = b.n[1], nz = b.n[2];
  const double cb = micromodulus(b.material.bulk_modulus, delta_);
  const double s0b = b.material.critical_stretch;
  const double syb = yield_stretch(b.material.bulk_modulus, b.material.yield_strength);
  const double* X = px.data();
  const double* Y = py.data();
  const double* Z = pz.data();
  const double* s0n = critical_stretch.data();
  const double w_min = opt_.critical_stretch_rule == StrengthRule::minimum ? 1. : 0.;
  // Contact between the two ends of a family bond (intact or broken) is applied here, in the
  // same pass; the Verlet list holds only pairs outside each other's family.
  const double c_df = opt_.contact.distance_factor;
  const double c_dmax = opt_.contact.max_distance_factor * opt_.spacing;
  const double c_kb = opt_.contact.contact_factor * cb * volume_ / delta_;
  // Each bond is computed once, from its end with the lexicographically positive offset
  // (the stencil is in lexicographic order, so the forward offsets are the upper half and the
  // reverse of offset k is K - 1 - k), and its force goes to both ends (Newton's third law);
  // both ends' copies of the bond state are written. Work unit: a slab ix (ny * nz nodes,
  // contiguous). For offset k the slab's nodes q and their neighbours q + d are two contiguous
  // runs; lanes whose z + dz leaves the row wrap into the next row, and are exactly the bonds
  // flagged absent, so the mask removes them. Reaction forces land in the same slab (a local
  // buffer) or in slab ix + m, m = 1..R (a global buffer per m, written only by slab ix - m).
  // A node's force is then ((own + same-slab reactions) + reactions from m = 1) + ... + m = R,
  // the same order whatever the number of threads.
  const std::size_t slab = ny * nz;
  const std::size_t R = reaction_slabs_;
  double* const G = reaction_.data(); // [m - 1][component][node]
  const std::uint8_t* act = active_.data();
  const double* inv_rho_n = inv_density_.data();
#pragma omp parallel
  {
    std::vector<double> fx(slab), fy(slab), fz(slab), bx(slab), by(slab), bz(slab);
#pragma omp for schedule(static)
    for (std::int64_t sx = 0; sx < std::int64_t(nx); ++sx) {
      const std::size_t i0 = b.first + std::size_t(sx) * slab; // node (ix, 0, 0)
      for (auto* v : {&fx, &fy, &fz, &bx, &by, &bz}) std::fill(v->begin(), v->end(), 0.);
      double* __restrict FX = fx.data();
      double* __restrict FY = fy.data();
      double* __restrict FZ = fz.data();
      for (std::size_t k = K / 2; k < K; ++k) {
        const auto& o = stencil_.offset[k];
        const long jx = long(sx) + o[0]; // o[0] >= 0 for forward offsets
        if (jx >= long(nx)) continue;
        const long shift = long(o[1]) * long(nz) + o[2]; // within-slab offset of the neighbour
        const long lo_l = std::max(0L, -shift), hi_l = std::min(long(slab), long(slab) - shift);
        if (hi_l <= lo_l) continue; // thin bodies: no node of the slab has this neighbour
        const std::size_t lo = std::size_t(lo_l), hi = std::size_t(hi_l);
        const std::int64_t d = b.linear_offset[k];
        const std::size_t kr = K - 1 - k; // the same bond seen from node j
        std::uint8_t* __restrict st = bond_state.data() + k * N + i0;
        std::uint8_t* __restrict st_r = bond_state.data() + kr * N + std::int64_t(i0) + d;
        double* __restrict sp =
            M == BondModel::microplastic ? plastic_stretch.data() + k * N + i0 : nullptr;
        double* __restrict sp_r = M == BondModel::microplastic
                                      ? plastic_stretch.data() + kr * N + std::int64_t(i0) + d
                                      : nullptr;
        const double* bc = Uniform ? nullptr : bond_c_.data() + k * N + i0;
        const double* bsy = Uniform ? nullptr : bond_sy_.data() + k * N + i0;
        const double* bl = Perturbed ? bond_length_.data() + k * N + i0 : nullptr;
        // reactions: TX[z] is node j's accumulator
        double* __restrict TX, * __restrict TY, * __restrict TZ;
        if (o[0] == 0) {
          TX = bx.data() + shift;
          TY = by.data() + shift;
          TZ = bz.data() + shift;
        } else {
          double* Gm = G + std::size_t(o[0] - 1) * 3 * N;
          TX = Gm + std::int64_t(i0) + d;
          TY = Gm + N + std::int64_t(i0) + d;
          TZ = Gm + 2 * N + std::int64_t(i0) + d;
        }
        const double wk = cb * stencil_.volume_factor[k] * volume_;
        const double inv_len = 1. / stencil_.length[k];
        const double dk = std::min(c_df * stencil_.length[k], c_dmax); // contact distance
        // heterogeneous contact stiffness: c_ij g_ij V from the stiffness row, without beta_k
        const double kc_scale = opt_.contact.contact_factor / (stencil_.volume_factor[k] * delta_);
        const double* Xi = X + i0;
        const double* Yi = Y + i0;
        const double* Zi = Z + i0;
        const double* Xj = X + std::int64_t(i0) + d;
        const double* Yj = Y + std::int64_t(i0) + d;
        const double* Zj = Z + std::int64_t(i0) + d;
        const double* s0i = s0n + i0;
        const double* s0j = s0n + std::int64_t(i0) + d;
#pragma omp simd
        for (std::size_t z = lo; z < hi; ++z) {
          const std::uint8_t state = st[z];
          const bool ok = state == intact;
          const double dx = Xj[z] - Xi[z], dy = Yj[z] - Yi[z], dz = Zj[z] - Zi[z];
          const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
          const double s = Perturbed ? (r - bl[z]) / bl[z] : r * inv_len - 1.; // stretch
          // minimum or arithmetic rule as an exact 0/1 blend (keeps the loop branch-free)
          const double s0 =
              Uniform ? s0b
                      : w_min * std::min(s0i[z], s0j[z]) + (1. - w_min) * (0.5 * (s0i[z] + s0j[z]));
          const bool fails = ok & (s > s0); // irreversible failure past the critical stretch
          const std::uint8_t next = fails ? broken : state;
          st[z] = next;
          st_r[z] = next;
          double e = s; // elastic part of the stretch: g(s) of eq. (33), Fig. 6
          if constexpr (M != BondModel::elastic_brittle) {
            const double sy = Uniform ? syb : bsy[z];
            if constexpr (M == BondModel::microelastic) {
              e = std::max(-sy, std::min(s, sy));
            } else {
              // plastic stretch p keeps |s - p| <= s_y: p <- clamp(p, s - s_y, s + s_y)
              const double p = sp[z];
              const double pn = std::max(s - sy, std::min(p, s + sy));
              const double pf = (ok & !fails) ? pn : p;
              sp[z] = pf;
              sp_r[z] = pf;
              e = s - pf;
            }
          }
          const double w = Uniform ? wk : bc[z];
          const double inv_r = 1. / r;
          double coef = (ok & !fails) ? w * e * inv_r : 0.;
          if constexpr (Contact) { // short-range repulsion, d = min(0.9 |xi|, 1.35 h)
            const double dc = Perturbed ? std::min(c_df * bl[z], c_dmax) : dk;
            const double kc = Uniform ? c_kb : bc[z] * kc_scale;
            coef -= (state != absent && r < dc) ? kc * (dc - r) * inv_r : 0.;
          }
          const double gx = coef * dx, gy = coef * dy, gz = coef * dz;
          FX[z] += gx;
          FY[z] += gy;
          FZ[z] += gz;
          TX[z] -= gx;
          TY[z] -= gy;
          TZ[z] -= gz;
        }
      }
      for (std::size_t q = 0; q < slab; ++q) { // force density, divided by rho below
        const std::size_t i = i0 + q;
        ax[i] = FX[q] + bx[q];
        ay[i] = FY[q] + by[q];
        az[i] = FZ[q] + bz[q];
      }
    }
    // every slab is done (implicit barrier): add the reactions from the slabs behind, in
    // order, and leave the buffers zero for the next step
    const std::int64_t first = std::int64_t(b.first), last = first + std::int64_t(b.size());
#pragma omp for schedule(static)
    for (std::int64_t i = first; i < last; ++i) {
      double f[3] = {ax[i], ay[i], az[i]};
      for (std::size_t m = 0; m < R; ++m)
        for (std::size_t c = 0; c < 3; ++c) {
          double& g = G[(m * 3 + c) * N + std::size_t(i)];
          f[c] += g;
          g = 0.;
        }
      const double inv_rho = act[i] ? inv_rho_n[i] : 0.;
      ax[i] = f[0] * inv_rho;
      ay[i] = f[1] * inv_rho;
      az[i] = f[2] * inv_rho;
    }
  }
}

void System::compute_bond_forces() {
  for (const auto& b : bodies_) {
    const bool U = uniform_, P = perturbed_;
    const bool C = opt_.contact.enabled;
#define PERISCALE_KERNEL_C(MODEL, UU, PP)                                                          \
  if (C)                                                                                           \
    bond_kernel<MODEL, UU, PP, true>(b);                                                           \
  else                                                                                             \
    bond_kernel<MODEL, UU, PP, false>(b);
#define PERISCALE_KERNEL(MODEL)                                                                    \
  if (U && !P) {                                                                                   \
    PERISCALE_KERNEL_C(MODEL, true, false)                                                         \
  } else if (U && P) {                                                                             \
    PERISCALE_KERNEL_C(MODEL, true, true)                                                          \
  } else if (!U && !P) {                                                                           \
    PERISCALE_KERNEL_C(MODEL, false, false)                                                        \
  } else {                                                                                         \
    PERISCALE_KERNEL_C(MODEL, false, true)                                                         \
  }
    switch (opt_.bond_model) {
    case BondModel::elastic_brittle:
      PERISCALE_KERNEL(BondModel::elastic_brittle) break;
    case BondModel::microelastic:
      PERISCALE_KERNEL(BondModel::microelastic) break;
    case BondModel::microplastic:
      PERISCALE_KERNEL(BondModel::microplastic) break;
    }
#undef PERISCALE_KERNEL
#undef PERISCALE_KERNEL_C
  }
}

// ---------------------------------------------------------------------------------------------
// Contact: Verlet list of pairs closer than d_ij + skin, from a cell list of the current
// positions; rebuilt once any node has moved more than skin/2 since the last build.
bool System::contact_list_stale() const {
  // A pair's status can change only if the two ends moved by `skin` relative to each other
  // since the build. |du_i - du_j| <= |du_i - u_c| + |du_j - u_c| for any u_c; we take u_c the
  // centre of the displacements' bounding box, so a rigid drift of everything (or half of a
  // relative drift) costs nothing: stale iff 2 max_i |du_i - u_c| >= skin.
  if (bx_.size() != size()) return true;
  const std::int64_t N = std::int64_t(size());
  double lo0 = INFINITY, lo1 = INFINITY, lo2 = INFINITY, hi0 = -INFINITY, hi1 = -INFINITY,
         hi2 = -INFINITY;
#pragma omp parallel for schedule(static) reduction(min                                            \
                                                    : lo0, lo1, lo2) reduction(max                 \
                                                                               : hi0, hi1, hi2)
  for (std::int64_t i = 0; i < N; ++i) {
    if (!active_[i]) continue;
    const double dx = px[i] - bx_[i], dy = py[i] - by_[i], dz = pz[i] - bz_[i];
    lo0 = std::min(lo0, dx), hi0 = std::max(hi0, dx);
    lo1 = std::min(lo1, dy), hi1 = std::max(hi1, dy);
    lo2 = std::min(lo2, dz), hi2 = std::max(hi2, dz);
  }
  const double c0 = 0.5 * (lo0 + hi0), c1 = 0.5 * (lo1 + hi1), c2 = 0.5 * (lo2 + hi2);
  const double lim = 0.25 * std::pow(opt_.contact.skin_factor * opt_.spacing, 2);
  bool stale = false;
#pragma omp parallel for schedule(static) reduction(|| : stale)
  for (std::int64_t i = 0; i < N; ++i) {
    if (!active_[i]) continue;
    const double dx = px[i] - bx_[i] - c0, dy = py[i] - by_[i] - c1, dz = pz[i] - bz_[i] - c2;
    if (dx * dx + dy * dy + dz * dz >= lim) stale = true;
  }
  return stale;
}

void System::build_contact_list() {
  const std::size_t N = size();
  const double h = opt_.spacing, skin = opt_.contact.skin_factor * h;
  const double dmax = opt_.contact.max_distance_factor * h;
  const double cell = dmax + skin;
  double lo[3] = {inf, inf, inf}, hi[3] = {-inf, -inf, -inf};
  for (std::size_t i = 0; i < N; ++i) {
    if (!active_[i]) continue;
    lo[0] = std::min(lo[0], px[i]), hi[0] = std::max(hi[0], px[i]);
    lo[1] = std::min(lo[1], py[i]), hi[1] = std::max(hi[1], py[i]);
    lo[2] = std::min(lo[2], pz[i]), hi[2] = std::max(hi[2], pz[i]);
  }
  std::int64_t nc[3];
  for (int a = 0; a < 3; ++a)
    nc[a] = std::max<std::int64_t>(1, std::int64_t((hi[a] - lo[a]) / cell) + 1);
  const double cells = double(nc[0]) * nc[1] * nc[2];
  // Nodes sorted by cell. Dense grid (counting sort) when the bounding box is compact; sorted
  // keys with binary search when fragments have spread far (any spread works).
  auto cell_of = [&](double x, int a) {
    return std::clamp<std::int64_t>(std::int64_t((x - lo[a]) / cell), 0, nc[a] - 1);
  };
  auto key = [&](std::int64_t a, std::int64_t b, std::int64_t c) {
    return std::uint64_t((a * nc[1] + b) * nc[2] + c);
  };
  // Scratch arrays persist between rebuilds: fresh memory costs page faults on every build.
  auto& node_key = scratch_.node_key;
  node_key.resize(N);
  for (std::size_t i = 0; i < N; ++i)
    node_key[i] = active_[i] ? key(cell_of(px[i], 0), cell_of(py[i], 1), cell_of(pz[i], 2))
                             : std::numeric_limits<std::uint64_t>::max();
  const bool dense = cells <= 8. * double(N) + 1024.;
  auto& cell_start = scratch_.cell_start;
  auto& order = scratch_.order;
  auto& sorted_keys = scratch_.sorted_keys;
  order.clear();
  sorted_keys.clear();
  if (dense) {
    cell_start.assign(std::size_t(cells) + 1, 0);
    for (std::size_t i = 0; i < N; ++i)
      if (active_[i]) ++cell_start[node_key[i] + 1];
    for (std::size_t c = 0; c < std::size_t(cells); ++c) cell_start[c + 1] += cell_start[c];
    order.resize(cell_start.back());
    auto& fill = scratch_.fill;
    fill.assign(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t i = 0; i < N; ++i)
      if (active_[i]) order[fill[node_key[i]]++] = std::uint32_t(i);
  } else {
    for (std::size_t i = 0; i < N; ++i)
      if (active_[i]) order.push_back(std::uint32_t(i));
    std::stable_sort(order.begin(), order.end(),
                     [&](std::uint32_t x, std::uint32_t y) { return node_key[x] < node_key[y]; });
    for (auto i : order) sorted_keys.push_back(node_key[i]);
  }
  // Sparse layout: occupied cells in an open-addressing hash table (key -> run in `order`).
  auto& ukey = scratch_.ukey;
  auto& ustart = scratch_.ustart;
  auto& table = scratch_.table;
  int table_bits = 1;
  if (!dense) {
    ukey.clear();
    ustart.clear();
    for (std::size_t q = 0; q < sorted_keys.size(); ++q)
      if (q == 0 || sorted_keys[q] != sorted_keys[q - 1]) {
        ukey.push_back(sorted_keys[q]);
        ustart.push_back(std::uint32_t(q));
      }
    ustart.push_back(std::uint32_t(sorted_keys.size()));
    while ((std::size_t(1) << table_bits) < 2 * ukey.size()) ++table_bits;
    table.assign(std::size_t(1) << table_bits, -1);
    for (std::size_t u = 0; u < ukey.size(); ++u) {
      std::size_t h = std::size_t((ukey[u] * 0x9E3779B97F4A7C15ull) >> (64 - table_bits));
      while (table[h] >= 0) h = (h + 1) & ((std::size_t(1) << table_bits) - 1);
      table[h] = std::int32_t(u);
    }
  }
  auto cell_range = [&](std::uint64_t c) -> std::pair<const std::uint32_t*, const std::uint32_t*> {
    if (dense) return {order.data() + cell_start[c], order.data() + cell_start[c + 1]};
    const std::size_t mask = (std::size_t(1) << table_bits) - 1;
    for (std::size_t h = std::size_t((c * 0x9E3779B97F4A7C15ull) >> (64 - table_bits));;
         h = (h + 1) & mask) {
      const std::int32_t u = table[h];
      if (u < 0) return {order.data(), order.data()}; // empty cell
      if (ukey[u] == c) return {order.data() + ustart[u], order.data() + ustart[u + 1]};
    }
  };
  const double df = opt_.contact.distance_factor;
  auto pair_distance = [&](std::size_t i, std::size_t j) {
    const double dx = rx[j] - rx[i], dy = ry[j] - ry[i], dz = rz[j] - rz[i];
    return std::min(df * std::sqrt(dx * dx + dy * dy + dz * dz), dmax);
  };
  const double reach2 = (dmax + skin) * (dmax + skin); // no pair beyond this can qualify
  const int m2 = int(std::floor(opt_.horizon_factor * opt_.horizon_factor * (1 + 1e-12)));
  auto same_family = [&](std::size_t i, std::size_t j) {
    if (node_body_[i] != node_body_[j]) return false;
    const int dx = lattice_ijk_[3 * j] - lattice_ijk_[3 * i];
    const int dy = lattice_ijk_[3 * j + 1] - lattice_ijk_[3 * i + 1];
    const int dz = lattice_ijk_[3 * j + 2] - lattice_ijk_[3 * i + 2];
    return dx * dx + dy * dy + dz * dz <= m2;
  };
  // Moved nodes: a pair of one body outside each other's family starts at least sqrt(m2 + 1) h
  // apart on the lattice, less twice the largest perturbation; it can come within reach only if
  // the two ends moved relative to each other by the rest (the margin), so at least one of them
  // moved by half the margin from the centre c of the body's displacement box. Only such
  // "moved" nodes, nodes in a cell next to one, and nodes near another body need a search, and
  // a pair of two unmoved nodes of one body is never listed. This is exact (the list is the one
  // the full search finds) and skips the search for all but the contact layer while the bodies
  // are intact and not heavily deformed.
  const std::size_t nb = bodies_.size();
  std::vector<std::array<double, 6>> box(nb, {inf, inf, inf, -inf, -inf, -inf}), ubox = box;
  for (std::size_t i = 0; i < N; ++i) {
    if (!active_[i]) continue;
    auto& bb = box[node_body_[i]];
    auto& ub = ubox[node_body_[i]];
    const double x[3] = {px[i], py[i], pz[i]};
    const double u[3] = {px[i] - rx[i], py[i] - ry[i], pz[i] - rz[i]};
    for (int a = 0; a < 3; ++a) {
      bb[a] = std::min(bb[a], x[a]), bb[3 + a] = std::max(bb[3 + a], x[a]);
      ub[a] = std::min(ub[a], u[a]), ub[3 + a] = std::max(ub[3 + a], u[a]);
    }
  }
  const double margin = std::sqrt(double(m2 + 1)) * h - 2. * max_perturbation_ - std::sqrt(reach2);
  auto& moved = scratch_.moved;
  moved.assign(N, margin <= 0. ? 1 : 0); // no margin (large perturbations): search everything
  if (margin > 0.) {
#pragma omp parallel for schedule(static)
    for (std::int64_t ii = 0; ii < std::int64_t(N); ++ii) {
      const std::size_t i = std::size_t(ii);
      if (!active_[i]) continue;
      const auto& ub = ubox[node_body_[i]];
      const double ux = px[i] - rx[i] - 0.5 * (ub[0] + ub[3]);
      const double uy = py[i] - ry[i] - 0.5 * (ub[1] + ub[4]);
      const double uz = pz[i] - rz[i] - 0.5 * (ub[2] + ub[5]);
      moved[i] = 4. * (ux * ux + uy * uy + uz * uz) >= margin * margin;
    }
  }
  // cells holding a moved node (dense layout; the sparse one searches every node of a body
  // that has a moved node)
  auto& hot = scratch_.hot;
  std::vector<std::uint8_t> body_moved(nb, 0);
  if (dense) hot.assign(std::size_t(cells), 0);
  for (std::size_t i = 0; i < N; ++i)
    if (active_[i] && moved[i]) {
      body_moved[node_body_[i]] = 1;
      if (dense) hot[node_key[i]] = 1;
    }
  const double reach = std::sqrt(reach2);
  auto near_other_body = [&](std::size_t i) {
    for (std::size_t bi = 0; bi < nb; ++bi) {
      if (bi == node_body_[i]) continue;
      const auto& bb = box[bi];
      if (px[i] > bb[0] - reach && px[i] < bb[3] + reach && py[i] > bb[1] - reach &&
          py[i] < bb[4] + reach && pz[i] > bb[2] - reach && pz[i] < bb[5] + reach)
        return true;
    }
    return false;
  };
  auto needs_search = [&](std::size_t i, std::int64_t c0, std::int64_t c1, std::int64_t c2) {
    if (moved[i] || near_other_body(i)) return true;
    if (!body_moved[node_body_[i]]) return false;
    if (!dense) return true;
    for (std::int64_t a = std::max<std::int64_t>(0, c0 - 1); a <= std::min(nc[0] - 1, c0 + 1); ++a)
      for (std::int64_t b = std::max<std::int64_t>(0, c1 - 1); b <= std::min(nc[1] - 1, c1 + 1);
           ++b)
        for (std::int64_t c = std::max<std::int64_t>(0, c2 - 1); c <= std::min(nc[2] - 1, c2 + 1);
             ++c)
          if (hot[key(a, b, c)]) return true;
    return false;
  };
  // One pass: each thread collects its (static, contiguous) range of nodes into its own buffer;
  // the buffers are then joined in thread order, which is node order.
  const int nt = omp_get_max_threads();
  auto& buf = scratch_.partners;
  auto& buf_d = scratch_.partner_distance;
  buf.resize(nt);
  buf_d.resize(nt);
  auto& count = scratch_.count;
  count.assign(N, 0);
  // Positions in cell order: a run of candidates is then contiguous in memory and its
  // distances are computed in one vectorized loop; only the few close ones go further.
  auto& sx = scratch_.sx;
  auto& sy = scratch_.sy;
  auto& sz = scratch_.sz;
  const std::size_t M = order.size();
  sx.resize(M);
  sy.resize(M);
  sz.resize(M);
#pragma omp parallel for schedule(static)
  for (std::int64_t q = 0; q < std::int64_t(M); ++q) {
    sx[q] = px[order[q]];
    sy[q] = py[order[q]];
    sz[q] = pz[order[q]];
  }
  const std::uint32_t* ord = order.data();
#pragma omp parallel num_threads(nt)
  {
    auto& mine = buf[omp_get_thread_num()];
    auto& mine_d = buf_d[omp_get_thread_num()];
    mine.clear();
    mine_d.clear();
    std::vector<double> r2buf;
#pragma omp for schedule(static)
    for (std::int64_t ii = 0; ii < std::int64_t(N); ++ii) {
      const std::size_t i = std::size_t(ii);
      if (!active_[i]) continue;
      const std::size_t begin = mine.size();
      const double xi = px[i], yi = py[i], zi = pz[i];
      const std::int64_t c0 = cell_of(xi, 0), c1 = cell_of(yi, 1), c2 = cell_of(zi, 2);
      if (!needs_search(i, c0, c1, c2)) continue;
      const bool i_moved = moved[i] != 0;
      for (std::int64_t a = std::max<std::int64_t>(0, c0 - 1); a <= std::min(nc[0] - 1, c0 + 1);
           ++a)
        for (std::int64_t b = std::max<std::int64_t>(0, c1 - 1); b <= std::min(nc[1] - 1, c1 + 1);
             ++b) {
          const std::int64_t cz0 = std::max<std::int64_t>(0, c2 - 1),
                             cz1 = std::min(nc[2] - 1, c2 + 1);
          // dense: cells (a, b, cz0..cz1) have consecutive keys, one run in cell order;
          // sparse: one run per occupied cell
          for (std::int64_t cz = cz0; cz <= (dense ? cz0 : cz1); ++cz) {
            std::size_t q0, q1;
            if (dense) {
              q0 = std::size_t(cell_range(key(a, b, cz0)).first - ord);
              q1 = std::max(q0, std::size_t(cell_range(key(a, b, cz1)).second - ord));
            } else {
              const auto r = cell_range(key(a, b, cz));
              q0 = std::size_t(r.first - ord);
              q1 = std::size_t(r.second - ord);
            }
            const std::size_t n = q1 - q0;
            if (r2buf.size() < n) r2buf.resize(2 * n);
            double* r2v = r2buf.data();
            const double* X = sx.data() + q0;
            const double* Y = sy.data() + q0;
            const double* Z = sz.data() + q0;
#pragma omp simd
            for (std::size_t q = 0; q < n; ++q) {
              const double dx = X[q] - xi, dy = Y[q] - yi, dz = Z[q] - zi;
              r2v[q] = dx * dx + dy * dy + dz * dz;
            }
            for (std::size_t q = 0; q < n; ++q) {
              if (r2v[q] >= reach2) continue;
              const std::uint32_t j = ord[q0 + q];
              if (j == i || (!i_moved && !moved[j] && node_body_[j] == node_body_[i]) ||
                  same_family(i, j))
                continue; // family pairs: in the bond kernel; two unmoved: out of reach
              const double d = pair_distance(i, j);
              if (r2v[q] < (d + skin) * (d + skin)) {
                mine.push_back(j);
                mine_d.push_back(d);
              }
            }
          } // cz
        }
      // partners in index order: the summation order never depends on the cell layout
      for (std::size_t a = begin + 1; a < mine.size(); ++a)
        for (std::size_t q = a; q > begin && mine[q - 1] > mine[q]; --q) {
          std::swap(mine[q - 1], mine[q]);
          std::swap(mine_d[q - 1], mine_d[q]);
        }
      count[i] = std::uint32_t(mine.size() - begin);
    }
  }
  contact_start_.assign(N + 1, 0);
  for (std::size_t i = 0; i < N; ++i) contact_start_[i + 1] = contact_start_[i] + count[i];
  contact_j_.clear();
  contact_d_.clear();
  if (contact_j_.capacity() < contact_start_[N]) { // grow with headroom: fresh pages are slow
    contact_j_.reserve(contact_start_[N] * 5 / 4);
    contact_d_.reserve(contact_start_[N] * 5 / 4);
    contact_k_.reserve(contact_start_[N] * 5 / 4);
  }
  for (int t = 0; t < nt; ++t) {
    contact_j_.insert(contact_j_.end(), buf[t].begin(), buf[t].end());
    contact_d_.insert(contact_d_.end(), buf_d[t].begin(), buf_d[t].end());
  }
  contact_k_.resize(contact_start_[N]);
  const double kscale = opt_.contact.contact_factor * volume_ / delta_;
#pragma omp parallel for schedule(static)
  for (std::int64_t ii = 0; ii < std::int64_t(N); ++ii) {
    const std::size_t i = std::size_t(ii);
    const double ci = micromodulus_[i];
    for (std::size_t p = contact_start_[i]; p < contact_start_[i + 1]; ++p) {
      const double cj = micromodulus_[contact_j_[p]];
      // force density coefficient: factor * c_ij * V_j / delta
      contact_k_[p] = kscale * (ci == cj ? ci : pair_stiffness(ci, cj));
    }
  }
  bx_ = px;
  by_ = py;
  bz_ = pz;
  ++contact_rebuilds_;
}

void System::compute_contact_forces() {
  if (contact_list_stale()) build_contact_list();
  const std::int64_t N = std::int64_t(size());
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < N; ++i) {
    double fx = 0., fy = 0., fz = 0.;
    for (std::size_t p = contact_start_[i]; p < contact_start_[i + 1]; ++p) {
      const std::size_t j = contact_j_[p];
      const double dx = px[j] - px[i], dy = py[j] - py[i], dz = pz[j] - pz[i];
      const double r2 = dx * dx + dy * dy + dz * dz, d = contact_d_[p];
      if (r2 >= d * d) continue;
      const double r = std::sqrt(r2);
      const double coef = -contact_k_[p] * (d - r) / r; // repulsive: along -(x_j - x_i)
      fx += coef * dx;
      fy += coef * dy;
      fz += coef * dz;
    }
    if (fx != 0. || fy != 0. || fz != 0.) {
      ax[i] += fx * inv_density_[i];
      ay[i] += fy * inv_density_[i];
      az[i] += fz * inv_density_[i];
    }
  }
}

void System::compute_forces() {
  if (!finalized_) throw std::logic_error("System::finalize() must be called first");
  compute_bond_forces();
  if (opt_.contact.enabled) compute_contact_forces();
}

void System::check_state() const {
  const std::int64_t N = std::int64_t(size());
  const double vmax2 = opt_.max_speed * opt_.max_speed;
  std::int64_t bad = N;
#pragma omp parallel for schedule(static) reduction(min : bad)
  for (std::int64_t i = 0; i < N; ++i) {
    const double v2 = vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
    if (!std::isfinite(v2) || v2 > vmax2 || !std::isfinite(px[i] + py[i] + pz[i]) ||
        !std::isfinite(ax[i] + ay[i] + az[i]))
      bad = std::min(bad, i);
  }
  if (bad == N) return;
  std::ostringstream os;
  const std::size_t i = std::size_t(bad);
  os << "unstable or non-finite state at step " << step_ << " (t = " << time_ << " s), node " << i
     << " of body '" << bodies_[body_of(i)].name << "': position (" << px[i] << ", " << py[i]
     << ", " << pz[i] << ") m, velocity (" << vx[i] << ", " << vy[i] << ", " << vz[i]
     << ") m/s, acceleration (" << ax[i] << ", " << ay[i] << ", " << az[i]
     << ") m/s^2; limit |v| <= solver/max_speed = " << opt_.max_speed
     << " m/s. Reduce solver/safety_factor (now " << opt_.safety_factor << ").";
  throw std::runtime_error(os.str());
}

void System::step() {
  if (!finalized_) throw std::logic_error("System::finalize() must be called first");
  const std::int64_t N = std::int64_t(size());
  const double dt = dt_, h = 0.5 * dt_;
  // velocity Verlet: half kick, drift, forces, half kick
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < N; ++i) {
    if (!active_[i]) continue;
    vx[i] += h * ax[i];
    vy[i] += h * ay[i];
    vz[i] += h * az[i];
    px[i] += dt * vx[i];
    py[i] += dt * vy[i];
    pz[i] += dt * vz[i];
  }
  compute_forces();
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < N; ++i) {
    if (!active_[i]) continue;
    vx[i] += h * ax[i];
    vy[i] += h * ay[i];
    vz[i] += h * az[i];
  }
  ++step_;
  time_ = double(step_) * dt_;
  check_state();
}

std::vector<double> System::damage() const {
  const std::size_t N = size(), K = stencil_.size();
  std::vector<double> d(N, 0.);
  for (std::size_t i = 0; i < N; ++i) {
    std::size_t b = 0, all = 0;
    for (std::size_t k = 0; k < K; ++k) {
      const auto s = bond_state[slot(i, k)];
      all += (s != absent);
      b += (s == broken);
    }
    d[i] = all ? double(b) / double(all) : 0.;
  }
  return d;
}

double System::elastic_energy_density(std::size_t i) const {
  // W_i = 1/2 sum_j w_ij V_j beta_ij with the micropotential w = c e^2 |xi| / 2 (Silling 2000),
  // e the elastic part of the stretch.
  const std::size_t K = stencil_.size();
  const BodyLattice& b = bodies_[body_of(i)];
  const double cb = micromodulus(b.material.bulk_modulus, delta_);
  const double syb = yield_stretch(b.material.bulk_modulus, b.material.yield_strength);
  double W = 0.;
  for (std::size_t k = 0; k < K; ++k) {
    if (bond_state[slot(i, k)] != intact) continue;
    const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
    const double dx = px[j] - px[i], dy = py[j] - py[i], dz = pz[j] - pz[i];
    const double r0 = bond_reference_length(i, k);
    const double s = (std::sqrt(dx * dx + dy * dy + dz * dz) - r0) / r0;
    double e = s;
    const double sy = uniform_ ? syb : bond_sy_[slot(i, k)];
    if (opt_.bond_model == BondModel::microelastic) e = std::clamp(s, -sy, sy);
    if (opt_.bond_model == BondModel::microplastic) e = s - plastic_stretch[slot(i, k)];
    const double wv = uniform_ ? cb * stencil_.volume_factor[k] * volume_ : bond_c_[slot(i, k)];
    W += 0.5 * 0.5 * wv * e * e * r0;
  }
  return W;
}

Energies System::energies() const {
  Energies E;
  for (std::size_t i = 0; i < size(); ++i) {
    if (!active_[i]) continue;
    E.kinetic += 0.5 * node_mass(i) * (vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]);
    E.elastic += elastic_energy_density(i) * volume_;
  }
  if (opt_.contact.enabled) { // family pairs (applied in the bond kernel): same potential
    const double df = opt_.contact.distance_factor;
    const double dmax = opt_.contact.max_distance_factor * opt_.spacing;
    for_each_present_bond([&](std::size_t i, std::size_t k, std::size_t j) {
      const double dx = px[j] - px[i], dy = py[j] - py[i], dz = pz[j] - pz[i];
      const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
      const double d = std::min(df * bond_reference_length(i, k), dmax);
      if (r >= d) return;
      const double kc =
          uniform_ ? opt_.contact.contact_factor *
                         micromodulus(bodies_[node_body_[i]].material.bulk_modulus, delta_) *
                         volume_ / delta_
                   : bond_c_[slot(i, k)] * opt_.contact.contact_factor /
                         (stencil_.volume_factor[k] * delta_);
      E.contact += 0.5 * 0.5 * kc * (d - r) * (d - r) * volume_;
    });
  }
  if (opt_.contact.enabled)
    for (std::size_t i = 0; i < size(); ++i)
      for (std::size_t p = contact_start_[i]; p < contact_start_[i + 1]; ++p) {
        const std::size_t j = contact_j_[p];
        const double dx = px[j] - px[i], dy = py[j] - py[i], dz = pz[j] - pz[i];
        const double r = std::sqrt(dx * dx + dy * dy + dz * dz), d = contact_d_[p];
        // pair potential k V_i V_j (d - r)^2 / 2 per unordered pair (each seen twice)
        if (r < d) E.contact += 0.5 * 0.5 * contact_k_[p] * (d - r) * (d - r) * volume_;
      }
  return E;
}

std::array<double, 3> System::momentum() const {
  std::array<double, 3> p{0., 0., 0.};
  for (std::size_t i = 0; i < size(); ++i) {
    if (!active_[i]) continue;
    const double m = node_mass(i);
    p[0] += m * vx[i];
    p[1] += m * vy[i];
    p[2] += m * vz[i];
  }
  return p;
}

double System::predicted_wave_speed(std::size_t body) const {
  const auto& b = bodies_.at(body);
  const double c = micromodulus(b.material.bulk_modulus, delta_);
  double C11 = 0.;
  for (std::size_t k = 0; k < stencil_.size(); ++k) {
    const double xx = stencil_.offset[k][0] * opt_.spacing, r = stencil_.length[k];
    C11 += 0.5 * c * stencil_.volume_factor[k] * volume_ * xx * xx * xx * xx / (r * r * r);
  }
  return std::sqrt(C11 / b.material.density);
}

std::size_t System::nearest_node(const std::array<double, 3>& p) const {
  std::size_t best = 0;
  double bd = inf;
  for (std::size_t i = 0; i < size(); ++i) {
    if (!active_[i]) continue;
    const double d =
        std::pow(rx[i] - p[0], 2) + std::pow(ry[i] - p[1], 2) + std::pow(rz[i] - p[2], 2);
    if (d < bd) bd = d, best = i;
  }
  return best;
}

void System::write_checkpoint(const std::string& path, const std::string& sig,
                              const std::function<void(h5::File&)>& extra) const {
  auto f = h5::File::create(path);
  const std::uint64_t N = size(), K = stencil_.size();
  f.write("/px", {N}, px.data());
  f.write("/py", {N}, py.data());
  f.write("/pz", {N}, pz.data());
  f.write("/vx", {N}, vx.data());
  f.write("/vy", {N}, vy.data());
  f.write("/vz", {N}, vz.data());
  f.write("/bond_state", {K, N}, bond_state.data());
  if (!plastic_stretch.empty()) f.write("/plastic_stretch", {K, N}, plastic_stretch.data());
  f.attribute("/", "signature", sig);
  f.attribute("/", "step", static_cast<double>(step_)); // exact below 2^53
  if (extra) extra(f);
  f.commit();
}

bool System::read_checkpoint(const std::string& path, const std::string& sig,
                             const std::function<void(const h5::File&)>& extra) {
  if (!std::filesystem::exists(path)) return false;
  auto f = h5::File::open_read(path);
  if (f.string_attribute("/", "signature") != sig) return false;
  const auto n = size();
  auto load = [&](const char* name, std::vector<double>& v) {
    auto d = f.read_doubles(name);
    if (d.size() != n) throw std::runtime_error(path + ": wrong size of " + name);
    v = std::move(d);
  };
  load("/px", px);
  load("/py", py);
  load("/pz", pz);
  load("/vx", vx);
  load("/vy", vy);
  load("/vz", vz);
  bond_state = f.read_bytes("/bond_state");
  if (!plastic_stretch.empty()) plastic_stretch = f.read_doubles("/plastic_stretch");
  step_ = std::size_t(f.double_attribute("/", "step"));
  time_ = double(step_) * dt_;
  if (extra) extra(f);
  if (opt_.contact.enabled) build_contact_list();
  compute_forces(); // accelerations of the saved state: a deterministic function of it
  return true;
}

std::uint64_t System::state_hash() const {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ull;
  };
  for (const auto* v : {&px, &py, &pz, &vx, &vy, &vz}) mix(v->data(), v->size() * sizeof(double));
  mix(bond_state.data(), bond_state.size());
  return h;
}

} // namespace periscale::peridynamics

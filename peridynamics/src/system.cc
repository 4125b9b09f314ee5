#include "periscale/peridynamics/system.h"

#include "periscale/core/hash.h"

#include "bond_kernel.h"
#include "periscale/core/errors.h"
#include "periscale/peridynamics/bond_models.h"
#include "periscale/randomfields/rng.h"

#include <omp.h>
#include <sys/mman.h>
#include <unistd.h>

#include "system_detail.h"
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace periscale::peridynamics {

namespace {

// node i's displacement by one perturb_reference_positions call: uniform in [-a, a]^3 from the
// node's own stream of the seed (x, y, z drawn in that order)
void add_perturbation(double a, std::uint64_t seed, std::size_t i, double& x, double& y,
                      double& z) {
  randomfields::Xoshiro256pp g(randomfields::stream_key(seed, 0x50455254ull, i));
  x += a * (2. * g.uniform_open() - 1.);
  y += a * (2. * g.uniform_open() - 1.);
  z += a * (2. * g.uniform_open() - 1.);
}

// the lattice's state of bond k of node (ix, iy, iz) of body b: absent where the stencil
// leaves the body
std::uint8_t lattice_state(const BodyLattice& b, const long c[3], const std::array<int, 3>& o) {
  for (int a = 0; a < 3; ++a)
    if (c[a] + o[a] < 0 || c[a] + o[a] >= long(b.n[a])) return absent;
  return intact;
}
} // namespace

void SolverOptions::validate() const {
  require_in_range("discretization/spacing", spacing, 0., inf, true, true);
  require_in_range("discretization/horizon_factor", horizon_factor, 1., 20., false, false);
  require_in_range("solver/safety_factor", safety_factor, 0., 1., true, false);
  require_in_range("contact/distance_factor", contact.distance_factor, 0., 1., true, false);
  require_in_range("contact/max_distance_factor", contact.max_distance_factor, 0., 3., true);
  require_in_range("contact/contact_factor", contact.contact_factor, 0., 1e3);
  require_in_range("contact/skin_factor", contact.skin_factor, 0., 2., true);
  require_in_range("contact/max_travel_fraction", contact.max_travel_fraction, 0., 1., true);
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
  if (specs.empty()) throw InvalidParameter("System(bodies)", "0", ">= 1 body");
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
    body_first_.push_back(b.first);
    body_n_.insert(body_n_.end(), b.n.begin(), b.n.end());
    bodies_.push_back(b);
  }
  // Bodies must not overlap: the boxes their lattices fill (n cells of h from the corner; n is
  // rounded, so this may exceed the nominal size), with a tolerance of a hundredth of a spacing.
  for (std::size_t a = 0; a < specs.size(); ++a)
    for (std::size_t c = a + 1; c < specs.size(); ++c) {
      bool overlap = true;
      for (int d = 0; d < 3; ++d) {
        const double lo = std::max(specs[a].corner[d], specs[c].corner[d]);
        const double hi = std::min(specs[a].corner[d] + double(bodies_[a].n[d]) * h,
                                   specs[c].corner[d] + double(bodies_[c].n[d]) * h);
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
  // (the accelerations are allocated by finalize: a distributed run holds its bond window's)
  for (auto* v : {&px, &py, &pz, &vx, &vy, &vz, &rx, &ry, &rz, &density, &bulk_modulus,
                  &yield_strength, &critical_stretch, &shear_modulus})
    resize(*v);
  active_.assign(total, 1);
  if (bodies_.size() > 255)
    throw InvalidParameter("System(bodies)", std::to_string(bodies_.size()), "<= 255 bodies");
  node_body_.assign(total, 0);
  // Bond states are allocated by finalize() (the rank's window only: a distributed run never
  // holds them all). Until then a bond is absent where the lattice stencil leaves the body or a
  // removed node ends it, and the recorded joints mark it (recorded_bond_state).
  bond_state.clear();
  bond_state_deferred_ = true;
  bond_lo_ = 0, bond_stride_ = total; // until finalize: every node (bond_slot = slot)
  property_lo_ = 0, property_stride_ = total;
  for (std::size_t bi = 0; bi < bodies_.size(); ++bi) {
    const auto& b = bodies_[bi];
    const auto& s = specs[bi];
    for (std::size_t i = 0; i < b.n[0]; ++i)
      for (std::size_t j = 0; j < b.n[1]; ++j)
        for (std::size_t k = 0; k < b.n[2]; ++k) {
          const std::size_t q = b.first + (i * b.n[1] + j) * b.n[2] + k;
          node_body_[q] = std::uint8_t(bi);
          rx[q] = px[q] = b.origin[0] + i * h;
          ry[q] = py[q] = b.origin[1] + j * h;
          rz[q] = pz[q] = b.origin[2] + k * h;
          vx[q] = s.velocity[0];
          vy[q] = s.velocity[1];
          vz[q] = s.velocity[2];
          density[q] = s.material.density;
          bulk_modulus[q] = s.material.bulk_modulus;
          shear_modulus[q] = s.material.shear_modulus;
          yield_strength[q] = s.material.yield_strength;
          critical_stretch[q] = s.material.critical_stretch;
        }
  }
  decompose(); // one rank until distribute(); finalize() decomposes again
}

int System::body_of(std::size_t i) const {
  for (std::size_t b = 0; b < bodies_.size(); ++b)
    if (i >= bodies_[b].first && i < bodies_[b].first + bodies_[b].size()) return int(b);
  return -1;
}

void System::perturb_reference_positions(double a, std::uint64_t seed, int body) {
  require_in_range("heterogeneity/node_perturbation", a, 0., 0.5);
  if (finalized_) throw std::logic_error("perturb_reference_positions after finalize()");
  // a recorded joint is applied by finalize with the reference positions it finds then
  if (!setup_cuts_.empty())
    throw std::logic_error("perturb_reference_positions after break_bonds_*: perturb first "
                           "(joints are applied at finalize, to the reference positions then)");
  const double amp = a * opt_.spacing;
  perturbations_.push_back({amp, seed, body});
  for (std::size_t i = 0; i < size(); ++i) {
    if (body >= 0 && body_of(i) != body) continue;
    add_perturbation(amp, seed, i, rx[i], ry[i], rz[i]);
    max_perturbation_ = std::max(max_perturbation_, std::sqrt(3.) * amp); // |offset| bound
    px[i] = rx[i];
    py[i] = ry[i];
    pz[i] = rz[i];
  }
  perturbed_ = a > 0.;
}

std::array<double, 3> System::recomputed_reference_position(std::size_t i) const {
  // the constructor's lattice position, then each perturbation in call order: the same
  // expressions as the stored values (bit-identical)
  const std::size_t bi = node_body_[i];
  const BodyLattice& b = bodies_[bi];
  const std::size_t q = i - b.first, nz = b.n[2], ny = b.n[1];
  const double h = opt_.spacing;
  std::array<double, 3> r{b.origin[0] + double(q / (ny * nz)) * h,
                          b.origin[1] + double((q / nz) % ny) * h,
                          b.origin[2] + double(q % nz) * h};
  for (const auto& p : perturbations_) {
    if (p.body < 0 || std::size_t(p.body) == bi)
      add_perturbation(p.amplitude, p.seed, i, r[0], r[1], r[2]);
  }
  return r;
}

void System::remove_node(std::size_t i) {
  if (finalized_) throw std::logic_error("remove_node after finalize()");
  if (i >= size())
    throw InvalidParameter("remove_node: node", std::to_string(i),
                           "[0, " + std::to_string(size()) + ")");
  // its bonds, both ways, become absent when finalize allocates the bond states
  active_[i] = 0;
  vx[i] = vy[i] = vz[i] = 0.;
}

std::size_t System::break_bonds_crossing_plane(const std::array<double, 3>& p,
                                               const std::array<double, 3>& n) {
  return break_bonds_through_slab(p, n, 0.);
}

std::size_t System::break_bonds_through_slab(const std::array<double, 3>& p,
                                             const std::array<double, 3>& normal, double thickness,
                                             int body, std::uint8_t mark) {
  if (mark != broken && mark != bond_cut)
    throw std::logic_error("break_bonds_through_slab: mark must be bond_broken or bond_cut");
  if (finalized_) throw std::logic_error("break_bonds_through_slab after finalize()");
  require_in_range("joint/thicknesses", thickness, 0., INFINITY);
  const double nn =
      std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
  if (!(nn > 0))
    throw InvalidParameter("break_bonds_through_slab(normal)", "0", "a nonzero vector");
  // distances matter only for a slab; the plane test needs just the sign (unscaled normal)
  const double scale = thickness > 0. ? 1. / nn : 1.;
  const std::array<double, 3> n{normal[0] * scale, normal[1] * scale, normal[2] * scale};
  const SetupCut cut{p, n, 0.5 * thickness, body, mark};
  // Recorded, applied when finalize allocates the bond states. The count: the bonds it
  // separates that are intact now (in the lattice, both ends present, no earlier joint's).
  const std::size_t K = stencil_.size();
  std::size_t count = 0;
  for (std::size_t bi = 0; bi < bodies_.size(); ++bi) {
    if (body >= 0 && int(bi) != body) continue;
    const auto& b = bodies_[bi];
    const long nb[3] = {long(b.n[0]), long(b.n[1]), long(b.n[2])};
    for (long ix = 0; ix < nb[0]; ++ix)
      for (long iy = 0; iy < nb[1]; ++iy)
        for (long iz = 0; iz < nb[2]; ++iz) {
          const std::size_t i = b.first + std::size_t((ix * nb[1] + iy) * nb[2] + iz);
          const long c[3] = {ix, iy, iz};
          for (std::size_t k = 0; k < K; ++k) {
            if (lattice_state(b, c, stencil_.offset[k]) != intact) continue;
            const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
            if (separates(cut, i, j) && changed_state(bi, i, j) == intact) ++count;
          }
        }
  }
  setup_cuts_.push_back(cut);
  return count;
}

bool System::separates(const SetupCut& c, std::size_t i, std::size_t j) const {
  const auto& p = c.point;
  const auto& n = c.normal;
  const auto ri = reference_position(i), rj = reference_position(j);
  const double si = (ri[0] - p[0]) * n[0] + (ri[1] - p[1]) * n[1] + (ri[2] - p[2]) * n[2];
  const double sj = (rj[0] - p[0]) * n[0] + (rj[1] - p[1]) * n[1] + (rj[2] - p[2]) * n[2];
  // thickness 0: the plane test of break_bonds_crossing_plane (s < 0 is one side)
  const bool same_side = c.half > 0
                             ? (si >= c.half && sj >= c.half) || (si <= -c.half && sj <= -c.half)
                             : (si < 0) == (sj < 0);
  return !same_side;
}

std::uint8_t System::changed_state(std::size_t bi, std::size_t i, std::size_t j) const {
  if (!active_[i] || !active_[j]) return absent; // a removed end (remove_node)
  for (const auto& c : setup_cuts_)              // the first joint that separates it marks it
    if ((c.body < 0 || std::size_t(c.body) == bi) && separates(c, i, j)) return c.mark;
  return intact;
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
  return StrengthMixing::mixed(a, b, r == StrengthRule::minimum);
}

std::uint8_t System::recorded_bond_state(std::size_t i, std::size_t k) const {
  const std::size_t bi = node_body_[i];
  const BodyLattice& b = bodies_[bi];
  const std::size_t q = i - b.first, nz = b.n[2], ny = b.n[1];
  const long c[3] = {long(q / (ny * nz)), long((q / nz) % ny), long(q % nz)};
  if (lattice_state(b, c, stencil_.offset[k]) == absent) return absent;
  return changed_state(bi, i, std::size_t(std::int64_t(i) + b.linear_offset[k]));
}

void System::materialize_bond_state() {
  if (!bond_state_deferred_) return;
  // the rows of [bond_lo_, bond_lo_ + bond_stride_) with the set-up changes applied: every node
  // on one rank, the window under distribute() (walked in lattice order, so no node's
  // coordinates need a division)
  const std::size_t K = stencil_.size(), lo = bond_lo_, hi = bond_lo_ + bond_stride_;
  bond_state.resize(K * bond_stride_);
  for (const auto& b : bodies_) {
    if (b.first >= hi || b.first + b.size() <= lo) continue;
    const long n[3] = {long(b.n[0]), long(b.n[1]), long(b.n[2])};
#pragma omp parallel for schedule(static)
    for (long ix = 0; ix < n[0]; ++ix)
      for (long iy = 0; iy < n[1]; ++iy)
        for (long iz = 0; iz < n[2]; ++iz) {
          const std::size_t q = b.first + std::size_t((ix * n[1] + iy) * n[2] + iz);
          if (q < lo || q >= hi) continue;
          const long c[3] = {ix, iy, iz};
          const std::size_t bi = std::size_t(&b - bodies_.data());
          for (std::size_t k = 0; k < K; ++k) {
            std::uint8_t st = lattice_state(b, c, stencil_.offset[k]);
            if (st == intact)
              st = changed_state(bi, q, std::size_t(std::int64_t(q) + b.linear_offset[k]));
            bond_state[bond_slot(q, k)] = st;
          }
        }
  }
  bond_state_deferred_ = false;
}

double System::bond_reference_length(std::size_t i, std::size_t k) const {
  if (!perturbed_) return stencil_.length[k];
  if (in_bond_window(i) && !bond_length_.empty()) return bond_length_[bond_slot(i, k)];
  // outside this rank's bond window: the same expression as the stored lengths (finalize)
  const std::size_t j = std::size_t(std::int64_t(i) + bodies_[body_of(i)].linear_offset[k]);
  const auto ri = reference_position(i), rj = reference_position(j);
  const double dx = rj[0] - ri[0], dy = rj[1] - ri[1], dz = rj[2] - ri[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

double System::lps_bond_weight(double r0, std::size_t k) const {
  return influence(r0) * stencil_.volume_factor[k] * volume_; // omega beta V
}

double System::influence(double r0) const {
  return StateLaw::influence(opt_.influence_function == InfluenceFunction::inverse_distance, delta_,
                             r0);
}

std::size_t System::half_bonds() const {
  require_bond_states("System::half_bonds");
  std::uint64_t n = 0; // each rank its own nodes' rows (exact on the owner)
  for (std::size_t k = 0; k < stencil_.size(); ++k)
    for (std::size_t i = own_begin_; i < own_end_; ++i)
      n += (bond_state[bond_slot(i, k)] != absent);
  return std::size_t(domain_.sum(n));
}

// ---------------------------------------------------------------------------------------------
// Bond forces: the kernel (bond_kernel.inc) is built for several instruction sets and chosen
// once per process; every build runs on any x86-64 CPU.
std::string to_string(KernelIsa i) {
  return kernel_isa_names.name(i);
}

KernelIsa select_kernel_isa() {
  static const KernelIsa chosen = [] {
#if defined(__x86_64__) && defined(__GNUC__)
    __builtin_cpu_init();
    const bool has_avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                          __builtin_cpu_supports("bmi2");
    const bool has_avx512 =
        has_avx2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
        __builtin_cpu_supports("avx512cd");
#else
    const bool has_avx2 = false, has_avx512 = false;
#endif
    const KernelIsa best = has_avx512 ? KernelIsa::avx512
                           : has_avx2 ? KernelIsa::avx2
                                      : KernelIsa::generic;
    const char* env = std::getenv("PERISCALE_KERNEL_ISA");
    if (!env || !*env || std::string(env) == "auto") return best;
    const std::string want = env;
    if (const auto i = kernel_isa_names.find(want)) {
      if (int(*i) > int(best))
        throw InvalidParameter("PERISCALE_KERNEL_ISA (environment)", want,
                               kernel_isa_names.allowed() + " up to what this CPU supports (" +
                                   to_string(best) + ")");
      return *i;
    }
    throw InvalidParameter("PERISCALE_KERNEL_ISA (environment)", want,
                           "auto|" + kernel_isa_names.allowed());
  }();
  return chosen;
}

std::string active_kernel_isa() {
  return to_string(select_kernel_isa());
}

void System::compute_bond_forces() {
  KernelData d;
  d.model = opt_.bond_model;
  d.uniform = uniform_;
  d.perturbed = perturbed_;
  d.contact = opt_.contact.enabled;
  d.K = stencil_.size();
  d.reaction_slabs = reaction_slabs_;
  d.bond_lo = bond_lo_;
  d.bond_stride = bond_stride_;
  d.property_lo = property_lo_;
  d.offset = stencil_.offset.data();
  d.length = stencil_.length.data();
  d.volume_factor = stencil_.volume_factor.data();
  d.px = px.data();
  d.py = py.data();
  d.pz = pz.data();
  d.ax = ax.data();
  d.ay = ay.data();
  d.az = az.data();
  d.bond_state = bond_state.data();
  d.plastic_stretch = plastic_stretch.empty() ? nullptr : plastic_stretch.data();
  d.bond_c = bond_c_.empty() ? nullptr : bond_c_.data();
  d.bond_sy = bond_sy_.empty() ? nullptr : bond_sy_.data();
  d.bond_length = bond_length_.empty() ? nullptr : bond_length_.data();
  d.critical_stretch = critical_stretch.data();
  d.active = active_.data();
  d.inv_density = inv_density_.data();
  d.reaction = reaction_.data();
  d.volume = volume_;
  d.delta = delta_;
  d.minimum_strength_rule = opt_.critical_stretch_rule == StrengthRule::minimum;
  d.contact_distance_factor = opt_.contact.distance_factor;
  d.contact_max_distance = opt_.contact.max_distance_factor * opt_.spacing;
  d.contact_factor = opt_.contact.contact_factor;
  if (is_state_based(opt_.bond_model)) {
    d.bulk_modulus = bulk_modulus.data();
    d.shear_modulus = shear_modulus.data();
    d.weighted_volume = weighted_volume_.data();
    d.dilatation = dilatation_.data();
    d.lps_a = lps_a_.data();
    d.lps_b = lps_b_.data();
    d.influence_inverse_distance = opt_.influence_function == InfluenceFunction::inverse_distance;
  }
  const KernelIsa isa = select_kernel_isa();
  for (const auto& b : bodies_) {
    KernelBody kb;
    kb.first = b.first;
    kb.nx = b.n[0];
    kb.ny = b.n[1];
    kb.nz = b.n[2];
    kb.linear_offset = b.linear_offset.data();
    kb.micromodulus = micromodulus(b.material.bulk_modulus, delta_);
    kb.critical_stretch = b.material.critical_stretch;
    kb.yield_stretch = yield_stretch(b.material.bulk_modulus, b.material.yield_strength);
    kb.compressive_yield_ratio = b.material.compressive_yield_ratio;
    const std::size_t bi = std::size_t(&b - bodies_.data());
    kb.has_cut = has_cut_[bi] != 0;
    kb.own_begin = slab_own_[2 * bi];
    kb.own_end = slab_own_[2 * bi + 1];
    if (kb.own_begin >= kb.own_end) continue; // none of this body's slabs is on this rank
    switch (isa) {
    case KernelIsa::avx512:
      isa_avx512::bond_forces(d, kb);
      break;
    case KernelIsa::avx2:
      isa_avx2::bond_forces(d, kb);
      break;
    case KernelIsa::generic:
      isa_generic::bond_forces(d, kb);
      break;
    }
  }
}

void System::compute_forces() {
  if (!finalized_) throw std::logic_error("System::finalize() must be called first");
  compute_bond_forces();
  if (opt_.contact.enabled) compute_contact_forces();
}

void System::check_state() const {
  const std::int64_t N = std::int64_t(size()), i0 = std::int64_t(own_begin_),
                     i1 = std::int64_t(own_end_);
  const double vmax2 = opt_.max_speed * opt_.max_speed;
  std::int64_t bad = N;
#pragma omp parallel for schedule(static) reduction(min : bad)
  for (std::int64_t i = i0; i < i1; ++i) {
    const std::size_t w = std::size_t(i) - bond_lo_, s = kin(std::size_t(i));
    const double v2 = vx[s] * vx[s] + vy[s] * vy[s] + vz[s] * vz[s];
    if (!std::isfinite(v2) || v2 > vmax2 || !std::isfinite(px[s] + py[s] + pz[s]) ||
        !std::isfinite(ax[w] + ay[w] + az[w]))
      bad = std::min(bad, i);
  }
  bad = domain_.min(bad);
  if (bad == N) return;
  const std::size_t i = std::size_t(bad);
  // the owner's values (every rank stops with the same message)
  double a[9] = {NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN};
  if (i >= own_begin_ && i < own_end_) { // the owner's values (its windows hold its nodes)
    const std::size_t s = kin(i), w = i - bond_lo_;
    const double v[9] = {px[s], py[s], pz[s], vx[s], vy[s], vz[s], ax[w], ay[w], az[w]};
    std::copy(v, v + 9, a);
  }
  domain_.broadcast(a, 9, owner_of(i));
  std::ostringstream os;
  os << "unstable or non-finite state at step " << step_ << " (t = " << time_ << " s), node " << i
     << " of body '" << bodies_[body_of(i)].name << "': position (" << a[0] << ", " << a[1] << ", "
     << a[2] << ") m, velocity (" << a[3] << ", " << a[4] << ", " << a[5] << ") m/s, acceleration ("
     << a[6] << ", " << a[7] << ", " << a[8]
     << ") m/s^2; limit |v| <= solver/max_speed = " << opt_.max_speed
     << " m/s. Reduce solver/safety_factor (now " << opt_.safety_factor << ").";
  throw std::runtime_error(os.str());
}

void System::step() {
  if (!finalized_) throw std::logic_error("System::finalize() must be called first");
  const std::int64_t i0 = std::int64_t(own_begin_), i1 = std::int64_t(own_end_);
  const double dt = dt_, h = 0.5 * dt_;
  // velocity Verlet: half kick, drift, forces, half kick (each rank its own nodes)
#pragma omp parallel for schedule(static)
  for (std::int64_t i = i0; i < i1; ++i) {
    if (!active_[i]) continue;
    const std::size_t w = std::size_t(i) - bond_lo_, s = kin(std::size_t(i));
    vx[s] += h * ax[w];
    vy[s] += h * ay[w];
    vz[s] += h * az[w];
    px[s] += dt * vx[s];
    py[s] += dt * vy[s];
    pz[s] += dt * vz[s];
  }
  if (distributed()) exchange_positions();
  compute_forces();
#pragma omp parallel for schedule(static)
  for (std::int64_t i = i0; i < i1; ++i) {
    if (!active_[i]) continue;
    const std::size_t w = std::size_t(i) - bond_lo_, s = kin(std::size_t(i));
    vx[s] += h * ax[w];
    vy[s] += h * ay[w];
    vz[s] += h * az[w];
  }
  ++step_;
  time_ = double(step_) * dt_;
  check_state();
}

std::vector<double> System::damage() const {
  // each rank its own nodes, then gathered: a node's damage reads only its own bond rows
  auto mine = owned_damage();
  if (!distributed()) return mine;
  std::vector<double> d(size(), 0.);
  std::copy(mine.begin(), mine.end(), d.begin() + std::ptrdiff_t(own_begin_));
  domain_.all_gather_nodes(d.data());
  return d;
}

std::vector<double> System::owned_damage() const {
  require_bond_states("System::damage");
  // per-offset rows: walk each row contiguously (a node-by-node walk strides by N per bond)
  const std::int64_t N = std::int64_t(own_end_), n0 = std::int64_t(own_begin_);
  const std::size_t K = stencil_.size();
  std::vector<double> d(own_end_ - own_begin_, 0.);
#pragma omp parallel
  {
    std::vector<std::uint16_t> all, b;
#pragma omp for schedule(static)
    for (std::int64_t c0 = n0; c0 < N; c0 += 4096) {
      const std::size_t c1 = std::size_t(std::min<std::int64_t>(N, c0 + 4096)),
                        n = c1 - std::size_t(c0);
      all.assign(n, 0);
      b.assign(n, 0);
      for (std::size_t k = 0; k < K; ++k) {
        const std::uint8_t* row = bond_state.data() + bond_slot(std::size_t(c0), k);
        for (std::size_t q = 0; q < n; ++q) {
          all[q] += row[q] != absent;
          b[q] += (row[q] == broken) | (row[q] == bond_cut);
        }
      }
      for (std::size_t q = 0; q < n; ++q)
        d[std::size_t(c0 - n0) + q] = all[q] ? double(b[q]) / double(all[q]) : 0.;
    }
  }
  return d;
}

std::array<double, 3> System::momentum() const {
  // summed over every node in index order; on several ranks the running sum is passed along
  // the ranks in rank order (each adds its own nodes), so no velocities are gathered and the
  // sum is the one-rank sum bit for bit
  std::array<double, 3> p{0., 0., 0.};
  sum_along_ranks(p.data(), 3, [&](double* acc) {
    for (std::size_t i = own_begin_; i < own_end_; ++i) {
      if (!active_[i]) continue;
      const double m = node_mass(i);
      const std::size_t s = kin(i);
      acc[0] += m * vx[s];
      acc[1] += m * vy[s];
      acc[2] += m * vz[s];
    }
  });
  return p;
}

double System::predicted_wave_speed(std::size_t body) const {
  const auto& b = bodies_.at(body);
  if (is_state_based(opt_.bond_model)) {
    double m = 0.;
    for (std::size_t k = 0; k < stencil_.size(); ++k) {
      const double r = stencil_.length[k];
      m += StateLaw::weighted_volume_term(lps_bond_weight(r, k), r);
    }
    double dev = 0.;
    for (std::size_t k = 0; k < stencil_.size(); ++k) {
      const double xx = stencil_.offset[k][0] * opt_.spacing, r = stencil_.length[k];
      const double q = xx * xx / r - r / 3.;
      dev += lps_bond_weight(r, k) * q * q;
    }
    const double C11 =
        StateLaw::uniaxial_modulus(b.material.bulk_modulus, b.material.shear_modulus, m, dev);
    return std::sqrt(C11 / b.material.density);
  }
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
    const auto r = reference_position(i);
    const double d = std::pow(r[0] - p[0], 2) + std::pow(r[1] - p[1], 2) + std::pow(r[2] - p[2], 2);
    if (d < bd) bd = d, best = i;
  }
  return best;
}

std::uint64_t System::state_hash() const {
  require_bond_states("System::state_hash");
  // Positions, velocities, then the bond states row by row, over all nodes, as on one rank.
  // Under distribute() each rank holds exact values for its own nodes only, so the hash goes
  // round the ranks (hash_rows). Nothing is gathered.
  const std::size_t K = stencil_.size(), n = own_end_ - own_begin_;
  std::vector<std::pair<const std::uint8_t*, std::size_t>> rows; // this rank's part of each row
  for (const auto* v : {&px, &py, &pz, &vx, &vy, &vz})
    rows.emplace_back(reinterpret_cast<const std::uint8_t*>(v->data() + kin(own_begin_)),
                      n * sizeof(double));
  for (std::size_t k = 0; k < K; ++k)
    rows.emplace_back(n ? bond_state.data() + bond_slot(own_begin_, k) : nullptr, n);
  return hash_rows(rows);
}

std::uint64_t
System::hash_rows(const std::vector<std::pair<const std::uint8_t*, std::size_t>>& rows) const {
  // A byte hash is sequential: rank q continues it over its part of a row and hands it on, the
  // last rank back to rank 0 for the next row.
  return domain_.pass_round(rows.size(), Fnv1a().value(), [&](std::size_t k, std::uint64_t v) {
    Fnv1a part(v);
    if (rows[k].second) part.add(rows[k].first, rows[k].second);
    return part.value();
  });
}

void System::require_bond_states(const char* what) const {
  if (bond_state_deferred_)
    throw std::logic_error(std::string(what) +
                           " reads the bond states: after finalize() (before it they are not "
                           "allocated; set-up changes are recorded and applied by finalize)");
}

} // namespace periscale::peridynamics

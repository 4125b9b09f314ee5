#include "periscale/peridynamics/system.h"

#include "periscale/core/hash.h"

#include "bond_kernel.h"
#include "periscale/core/errors.h"
#include "periscale/peridynamics/bond_models.h"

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
  require_in_range("solver/micromodulus_exponent", micromodulus_exponent, -3., 3.);
  if (is_state_based(bond_model) && micromodulus_exponent != 0.)
    throw InvalidParameter("solver/micromodulus_exponent", format_double(micromodulus_exponent),
                           "0 with solver/bond_model = lps",
                           "the state-based model takes its profile from influence_function");
}

System::System(const std::vector<BodySpec>& specs, const SolverOptions& opt)
    : opt_((opt.validate(), opt)),
      lattice_(specs, opt.spacing, opt.horizon_factor, opt.partial_volume) {
  const double h = opt_.spacing;
  delta_ = lattice_.horizon();
  volume_ = lattice_.node_volume();
  lattice_.set_micromodulus_exponent(opt_.micromodulus_exponent);
  const std::size_t total = lattice_.size();
  auto resize = [&](std::vector<double>& v) { v.assign(total, 0.); };
  // (the accelerations are allocated by finalize: a distributed run holds its bond window's)
  for (auto* v : {&px, &py, &pz, &vx, &vy, &vz, &rx, &ry, &rz, &density, &bulk_modulus,
                  &yield_strength, &critical_stretch, &shear_modulus})
    resize(*v);
  // Bond states are allocated by finalize() (the rank's window only: a distributed run never
  // holds them all). Until then a bond is absent where the lattice stencil leaves the body or a
  // removed node ends it, and the recorded joints mark it (recorded_bond_state).
  bond_state.clear();
  bond_state_deferred_ = true;
  domain_.set_bond_window(0, total); // until finalize: every node (bond_slot = slot)
  domain_.set_property_window(0, total);
  for (std::size_t bi = 0; bi < lattice_.bodies().size(); ++bi) {
    const auto& b = lattice_.bodies()[bi];
    const auto& s = specs[bi];
    for (std::size_t i = 0; i < b.n[0]; ++i)
      for (std::size_t j = 0; j < b.n[1]; ++j)
        for (std::size_t k = 0; k < b.n[2]; ++k) {
          const std::size_t q = b.first + (i * b.n[1] + j) * b.n[2] + k;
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

void System::perturb_reference_positions(double a, std::uint64_t seed, int body) {
  require_in_range("heterogeneity/node_perturbation", a, 0., 0.5);
  if (finalized_) throw std::logic_error("perturb_reference_positions after finalize()");
  // a recorded joint is applied by finalize with the reference positions it finds then
  if (lattice_.has_cuts())
    throw std::logic_error("perturb_reference_positions after break_bonds_*: perturb first "
                           "(joints are applied at finalize, to the reference positions then)");
  lattice_.perturb(a * opt_.spacing, seed, body, rx.data(), ry.data(), rz.data());
  for (std::size_t i = 0; i < size(); ++i) {
    if (body >= 0 && body_of(i) != body) continue;
    px[i] = rx[i];
    py[i] = ry[i];
    pz[i] = rz[i];
  }
}

void System::remove_node(std::size_t i) {
  if (finalized_) throw std::logic_error("remove_node after finalize()");
  if (i >= size())
    throw InvalidParameter("remove_node: node", std::to_string(i),
                           "[0, " + std::to_string(size()) + ")");
  // its bonds, both ways, become absent when finalize allocates the bond states
  lattice_.remove_node(i);
  vx[i] = vy[i] = vz[i] = 0.;
}

std::size_t System::break_bonds_crossing_plane(const std::array<double, 3>& p,
                                               const std::array<double, 3>& n) {
  return break_bonds_through_slab(p, n, 0.);
}

std::size_t System::break_bonds_through_slab(const std::array<double, 3>& p,
                                             const std::array<double, 3>& normal, double thickness,
                                             int body, std::uint8_t mark, const Shape* extent) {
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
  SetupCut cut{p, n, 0.5 * thickness, body, mark};
  if (extent) cut.extent = *extent;
  // Recorded, applied when finalize allocates the bond states. The count: the bonds it
  // separates that are intact now (in the lattice, both ends present, no earlier joint's).
  const std::size_t K = lattice_.stencil().size();
  const auto ref = [this](std::size_t n) { return reference_position(n); };
  std::size_t count = 0;
  for (std::size_t bi = 0; bi < lattice_.bodies().size(); ++bi) {
    if (body >= 0 && int(bi) != body) continue;
    const auto& b = lattice_.bodies()[bi];
    const long nb[3] = {long(b.n[0]), long(b.n[1]), long(b.n[2])};
    for (long ix = 0; ix < nb[0]; ++ix)
      for (long iy = 0; iy < nb[1]; ++iy)
        for (long iz = 0; iz < nb[2]; ++iz) {
          const std::size_t i = b.first + std::size_t((ix * nb[1] + iy) * nb[2] + iz);
          const long c[3] = {ix, iy, iz};
          for (std::size_t k = 0; k < K; ++k) {
            if (lattice_.stencil_state(b, c, k) != intact) continue;
            const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
            if (Lattice::separates(cut, reference_position(i), reference_position(j)) &&
                lattice_.changed_state(bi, i, j, ref) == intact)
              ++count;
          }
        }
  }
  lattice_.add_cut(cut);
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
  return StrengthMixing::mixed(a, b, r == StrengthRule::minimum);
}

void System::materialize_bond_state() {
  if (!bond_state_deferred_) return;
  // the rows of [domain_.bond_lo(), domain_.bond_lo() + domain_.bond_stride()) with the set-up
  // changes applied: every node on one rank, the window under distribute() (walked in lattice
  // order, so no node's coordinates need a division)
  const std::size_t K = lattice_.stencil().size(), lo = domain_.bond_lo(),
                    hi = domain_.bond_lo() + domain_.bond_stride();
  const auto ref = [this](std::size_t n) { return reference_position(n); };
  bond_state.resize(K * domain_.bond_stride());
  for (const auto& b : lattice_.bodies()) {
    if (b.first >= hi || b.first + b.size() <= lo) continue;
    const long n[3] = {long(b.n[0]), long(b.n[1]), long(b.n[2])};
#pragma omp parallel for schedule(static)
    for (long ix = 0; ix < n[0]; ++ix)
      for (long iy = 0; iy < n[1]; ++iy)
        for (long iz = 0; iz < n[2]; ++iz) {
          const std::size_t q = b.first + std::size_t((ix * n[1] + iy) * n[2] + iz);
          if (q < lo || q >= hi) continue;
          const long c[3] = {ix, iy, iz};
          const std::size_t bi = std::size_t(&b - lattice_.bodies().data());
          for (std::size_t k = 0; k < K; ++k) {
            std::uint8_t st = lattice_.stencil_state(b, c, k);
            if (st == intact)
              st = lattice_.changed_state(bi, q, std::size_t(std::int64_t(q) + b.linear_offset[k]),
                                          ref);
            bond_state[bond_slot(q, k)] = st;
          }
        }
  }
  bond_state_deferred_ = false;
}

double System::bond_reference_length(std::size_t i, std::size_t k) const {
  if (!lattice_.perturbed()) return lattice_.stencil().length[k];
  if (domain_.in_bond_window(i) && !bond_length_.empty()) return bond_length_[bond_slot(i, k)];
  // outside this rank's bond window: the same expression as the stored lengths (finalize)
  const std::size_t j =
      std::size_t(std::int64_t(i) + lattice_.bodies()[body_of(i)].linear_offset[k]);
  const auto ri = reference_position(i), rj = reference_position(j);
  const double dx = rj[0] - ri[0], dy = rj[1] - ri[1], dz = rj[2] - ri[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

double System::lps_bond_weight(double r0, std::size_t k) const {
  return influence(r0) * lattice_.stencil().volume_factor[k] * volume_; // omega beta V
}

double System::influence(double r0) const {
  return StateLaw::influence(opt_.influence_function == InfluenceFunction::inverse_distance, delta_,
                             r0);
}

std::size_t System::half_bonds() const {
  require_bond_states("System::half_bonds");
  std::uint64_t n = 0; // each rank its own nodes' rows (exact on the owner)
  for (std::size_t k = 0; k < lattice_.stencil().size(); ++k)
    for (std::size_t i = domain_.own_begin(); i < domain_.own_end(); ++i)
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
  d.perturbed = lattice_.perturbed();
  d.contact = opt_.contact.enabled;
  d.K = lattice_.stencil().size();
  d.reaction_slabs = reaction_slabs_;
  d.bond_lo = domain_.bond_lo();
  d.bond_stride = domain_.bond_stride();
  d.property_lo = domain_.property_lo();
  d.offset = lattice_.stencil().offset.data();
  d.length = lattice_.stencil().length.data();
  d.volume_factor = lattice_.stencil().volume_factor.data();
  d.micromodulus_factor = lattice_.stencil().micromodulus_factor.data();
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
  d.active = lattice_.active_flags();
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
  for (const auto& b : lattice_.bodies()) {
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
    const std::size_t bi = std::size_t(&b - lattice_.bodies().data());
    kb.has_cut = has_cut_[bi] != 0;
    kb.own_begin = domain_.owned_slabs()[2 * bi];
    kb.own_end = domain_.owned_slabs()[2 * bi + 1];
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
  if (!loads_.empty()) // at the time of the positions: t + dt inside a step
    loads_.add_accelerations(double(step_ + (stepping_ ? 1 : 0)) * dt_, opt_.spacing, ax.data(),
                             ay.data(), az.data());
}

void System::check_state() const {
  const std::int64_t N = std::int64_t(size()), i0 = std::int64_t(domain_.own_begin()),
                     i1 = std::int64_t(domain_.own_end());
  const double vmax2 = opt_.max_speed * opt_.max_speed;
  std::int64_t bad = N;
  const std::int64_t s0 = i1 > i0 ? std::int64_t(kinematic_slot(std::size_t(i0))) : 0;
#pragma omp parallel for schedule(static) reduction(min : bad)
  for (std::int64_t i = i0; i < i1; ++i) {
    const std::size_t w = std::size_t(i) - domain_.bond_lo(), s = std::size_t(s0 + (i - i0));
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
  if (i >= domain_.own_begin() &&
      i < domain_.own_end()) { // the owner's values (its windows hold its nodes)
    const std::size_t s = kinematic_slot(i), w = i - domain_.bond_lo();
    const double v[9] = {px[s], py[s], pz[s], vx[s], vy[s], vz[s], ax[w], ay[w], az[w]};
    std::copy(v, v + 9, a);
  }
  domain_.broadcast(a, 9, owner_of(i));
  std::ostringstream os;
  os << "unstable or non-finite state at step " << step_ << " (t = " << time_ << " s), node " << i
     << " of body '" << lattice_.bodies()[body_of(i)].name << "': position (" << a[0] << ", "
     << a[1] << ", " << a[2] << ") m, velocity (" << a[3] << ", " << a[4] << ", " << a[5]
     << ") m/s, acceleration (" << a[6] << ", " << a[7] << ", " << a[8]
     << ") m/s^2; limit |v| <= solver/max_speed = " << opt_.max_speed
     << " m/s. Reduce solver/safety_factor (now " << opt_.safety_factor << ").";
  throw std::runtime_error(os.str());
}

void System::step() {
  if (!finalized_) throw std::logic_error("System::finalize() must be called first");
  const std::int64_t i0 = std::int64_t(domain_.own_begin()), i1 = std::int64_t(domain_.own_end());
  const double dt = dt_, h = 0.5 * dt_;
  // the own nodes' slots are consecutive: node i at s0 + (i - i0) (Domain::slot)
  const std::int64_t s0 = i1 > i0 ? std::int64_t(kinematic_slot(std::size_t(i0))) : 0;
  const bool constrained = !boundaries_.empty();
  if (constrained) boundaries_.save_start(boundary_arrays());
  if (!loads_.empty()) loads_.save_start(px.data(), py.data(), pz.data());
    // velocity Verlet: half kick, drift, forces, half kick (each rank its own nodes)
#pragma omp parallel for schedule(static)
  for (std::int64_t i = i0; i < i1; ++i) {
    if (!lattice_.active(i)) continue;
    const std::size_t w = std::size_t(i) - domain_.bond_lo(), s = std::size_t(s0 + (i - i0));
    vx[s] += h * ax[w];
    vy[s] += h * ay[w];
    vz[s] += h * az[w];
    px[s] += dt * vx[s];
    py[s] += dt * vy[s];
    pz[s] += dt * vz[s];
  }
  if (constrained)
    boundaries_.impose_half_step(boundary_arrays(), time_, double(step_ + 1) * dt_, dt);
  if (distributed()) exchange_positions();
  stepping_ = true;
  compute_forces();
  stepping_ = false;
#pragma omp parallel for schedule(static)
  for (std::int64_t i = i0; i < i1; ++i) {
    if (!lattice_.active(i)) continue;
    const std::size_t w = std::size_t(i) - domain_.bond_lo(), s = std::size_t(s0 + (i - i0));
    vx[s] += h * ax[w];
    vy[s] += h * ay[w];
    vz[s] += h * az[w];
  }
  if (constrained) boundaries_.finish_step(boundary_arrays(), time_, double(step_ + 1) * dt_, dt);
  if (!loads_.empty())
    loads_.finish_step(px.data(), py.data(), pz.data(), time_, double(step_ + 1) * dt_,
                       opt_.spacing);
  ++step_;
  time_ = double(step_) * dt_;
  check_state();
}

std::vector<double> System::damage() const {
  // each rank its own nodes, then gathered: a node's damage reads only its own bond rows
  auto mine = owned_damage();
  if (!distributed()) return mine;
  std::vector<double> d(size(), 0.);
  std::copy(mine.begin(), mine.end(), d.begin() + std::ptrdiff_t(domain_.own_begin()));
  domain_.all_gather_nodes(d.data());
  return d;
}

std::vector<double> System::owned_damage() const {
  require_bond_states("System::damage");
  // per-offset rows: walk each row contiguously (a node-by-node walk strides by N per bond)
  const std::int64_t N = std::int64_t(domain_.own_end()), n0 = std::int64_t(domain_.own_begin());
  const std::size_t K = lattice_.stencil().size();
  std::vector<double> d(domain_.own_end() - domain_.own_begin(), 0.);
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
    for (std::size_t i = domain_.own_begin(); i < domain_.own_end(); ++i) {
      if (!lattice_.active(i)) continue;
      const double m = node_mass(i);
      const std::size_t s = kinematic_slot(i);
      acc[0] += m * vx[s];
      acc[1] += m * vy[s];
      acc[2] += m * vz[s];
    }
  });
  return p;
}

double System::predicted_wave_speed(std::size_t body) const {
  const auto& b = lattice_.bodies().at(body);
  if (is_state_based(opt_.bond_model)) {
    double m = 0.;
    for (std::size_t k = 0; k < lattice_.stencil().size(); ++k) {
      const double r = lattice_.stencil().length[k];
      m += StateLaw::weighted_volume_term(lps_bond_weight(r, k), r);
    }
    double dev = 0.;
    for (std::size_t k = 0; k < lattice_.stencil().size(); ++k) {
      const double xx = lattice_.stencil().offset[k][0] * opt_.spacing,
                   r = lattice_.stencil().length[k];
      const double q = xx * xx / r - r / 3.;
      dev += lps_bond_weight(r, k) * q * q;
    }
    const double C11 =
        StateLaw::uniaxial_modulus(b.material.bulk_modulus, b.material.shear_modulus, m, dev);
    return std::sqrt(C11 / b.material.density);
  }
  const double c = micromodulus(b.material.bulk_modulus, delta_);
  double C11 = 0.;
  for (std::size_t k = 0; k < lattice_.stencil().size(); ++k) {
    const double xx = lattice_.stencil().offset[k][0] * opt_.spacing,
                 r = lattice_.stencil().length[k];
    C11 += 0.5 * c * lattice_.stencil().volume_factor[k] *
           lattice_.stencil().micromodulus_factor[k] * volume_ * xx * xx * xx * xx / (r * r * r);
  }
  return std::sqrt(C11 / b.material.density);
}

std::size_t System::nearest_node(const std::array<double, 3>& p) const {
  std::size_t best = 0;
  double bd = inf;
  for (std::size_t i = 0; i < size(); ++i) {
    if (!lattice_.active(i)) continue;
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
  const std::size_t K = lattice_.stencil().size(), n = domain_.own_end() - domain_.own_begin();
  std::vector<std::pair<const std::uint8_t*, std::size_t>> rows; // this rank's part of each row
  for (const auto* v : {&px, &py, &pz, &vx, &vy, &vz})
    rows.emplace_back(
        reinterpret_cast<const std::uint8_t*>(v->data() + kinematic_slot(domain_.own_begin())),
        n * sizeof(double));
  for (std::size_t k = 0; k < K; ++k)
    rows.emplace_back(n ? bond_state.data() + bond_slot(domain_.own_begin(), k) : nullptr, n);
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

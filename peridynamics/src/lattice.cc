#include "periscale/peridynamics/lattice.h"

#include "periscale/core/errors.h"
#include "periscale/randomfields/rng.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace periscale::peridynamics {

namespace {
constexpr double inf = std::numeric_limits<double>::infinity();

// a body with a shape: its box is the shape's bounding box
BodySpec with_bounding_box(const BodySpec& spec) {
  if (!spec.shape) return spec;
  validate(*spec.shape, spec.name + "/shape");
  BodySpec s = spec;
  const auto bb = bounding_box(*spec.shape);
  for (int a = 0; a < 3; ++a) {
    s.corner[a] = bb[0][a];
    s.size[a] = bb[1][a] - bb[0][a];
  }
  return s;
}

// node i's displacement by one perturbation: uniform in [-a, a]^3 from the node's own stream of
// the seed (x, y, z drawn in that order)
void add_perturbation(double a, std::uint64_t seed, std::size_t i, double& x, double& y,
                      double& z) {
  randomfields::Xoshiro256pp g(randomfields::stream_key(seed, 0x50455254ull, i));
  x += a * (2. * g.uniform_open() - 1.);
  y += a * (2. * g.uniform_open() - 1.);
  z += a * (2. * g.uniform_open() - 1.);
}
} // namespace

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
        s.micromodulus_factor.push_back(1.);
      }
  return s;
}

std::vector<double> micromodulus_profile(const Stencil& s, double delta, double alpha) {
  std::vector<double> g(s.size(), 1.);
  if (alpha == 0.) return g;
  double constant = 0., profiled = 0.;
  for (std::size_t k = 0; k < s.size(); ++k) {
    g[k] = std::pow(delta / s.length[k], alpha);
    constant += s.volume_factor[k] * s.length[k];
    profiled += s.volume_factor[k] * g[k] * s.length[k];
  }
  for (auto& v : g) v *= constant / profiled;
  return g;
}

LongWaveExpansion long_wave_expansion(const Stencil& s, double h, double delta, double alpha,
                                      double c) {
  const auto g = micromodulus_profile(s, delta, alpha);
  const double V = h * h * h;
  LongWaveExpansion e;
  for (std::size_t k = 0; k < s.size(); ++k) {
    const double x = s.offset[k][0] * h, r = s.length[k];
    const double w = c * g[k] * s.volume_factor[k] * V * x * x / (r * r * r);
    e.C11 += w * x * x / 2.;
    e.D += w * x * x * x * x / 24.;
  }
  return e;
}

std::optional<BodyClash> bodies_too_close(const std::vector<BodySpec>& in, double h) {
  struct Box {
    std::array<double, 3> corner;
    std::array<long long, 3> n;
    const Shape* shape;
  };
  std::vector<Box> box;
  for (const auto& spec : in) {
    const BodySpec s = with_bounding_box(spec);
    Box b{s.corner, {}, spec.shape ? &*spec.shape : nullptr};
    for (int a = 0; a < 3; ++a) b.n[a] = std::max<long long>(1, std::llround(s.size[a] / h));
    box.push_back(b);
  }
  // node (i, j, k) of a box sits at the cell centre corner + (i + 1/2) h; present: in the shape
  const auto position = [h](const Box& b, const std::array<long long, 3>& q) {
    return std::array<double, 3>{b.corner[0] + (double(q[0]) + 0.5) * h,
                                 b.corner[1] + (double(q[1]) + 0.5) * h,
                                 b.corner[2] + (double(q[2]) + 0.5) * h};
  };
  const auto present = [](const Box& b, const std::array<double, 3>& x) {
    return !b.shape || contains(*b.shape, x);
  };
  for (std::size_t c = 1; c < box.size(); ++c)
    for (std::size_t a = 0; a < c; ++a) {
      const Box &A = box[a], &C = box[c];
      // C's nodes within one spacing of A's box (the others cannot come closer than h)
      std::array<long long, 3> lo{}, hi{};
      bool any = true;
      for (int d = 0; d < 3; ++d) {
        const double from = A.corner[d] - h, to = A.corner[d] + double(A.n[d]) * h + h;
        lo[d] = std::max(0LL, (long long)std::floor((from - C.corner[d]) / h - 0.5));
        hi[d] = std::min(C.n[d] - 1, (long long)std::ceil((to - C.corner[d]) / h - 0.5));
        any = any && lo[d] <= hi[d];
      }
      if (!any) continue;
      std::optional<BodyClash> worst;
      for (long long i = lo[0]; i <= hi[0]; ++i)
        for (long long j = lo[1]; j <= hi[1]; ++j)
          for (long long k = lo[2]; k <= hi[2]; ++k) {
            const auto x = position(C, {i, j, k});
            if (!present(C, x)) continue;
            // A's nodes about x: the cell holding it and its neighbours
            std::array<long long, 3> q{};
            for (int d = 0; d < 3; ++d)
              q[d] = (long long)std::floor((x[d] - A.corner[d]) / h - 0.5);
            for (long long di = -1; di <= 2; ++di)
              for (long long dj = -1; dj <= 2; ++dj)
                for (long long dk = -1; dk <= 2; ++dk) {
                  const std::array<long long, 3> p{q[0] + di, q[1] + dj, q[2] + dk};
                  if (p[0] < 0 || p[1] < 0 || p[2] < 0 || p[0] >= A.n[0] || p[1] >= A.n[1] ||
                      p[2] >= A.n[2])
                    continue;
                  const auto y = position(A, p);
                  const double r =
                      std::sqrt((x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) +
                                (x[2] - y[2]) * (x[2] - y[2]));
                  if (r >= 0.99 * h || (worst && r >= worst->distance) || !present(A, y)) continue;
                  worst = BodyClash{c, a, r};
                }
          }
      if (worst) return worst;
    }
  return std::nullopt;
}

Lattice::Lattice(const std::vector<BodySpec>& specs, double h, double horizon_factor,
                 PartialVolume pv)
    : spacing_(h), horizon_(horizon_factor * h), stencil_(make_stencil(h, horizon_factor, pv)) {
  if (specs.empty()) throw InvalidParameter("System(bodies)", "0", ">= 1 body");
  if (specs.size() > 255)
    throw InvalidParameter("System(bodies)", std::to_string(specs.size()), "<= 255 bodies");
  const std::size_t K = stencil_.size();
  std::size_t total = 0;
  for (const auto& spec : specs) {
    const BodySpec s = with_bounding_box(spec);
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
  // Bodies must not overlap: their present nodes at least 0.99 h apart (bodies_too_close).
  if (const auto clash = bodies_too_close(specs, h))
    throw InvalidParameter(
        specs[clash->body].shape ? specs[clash->body].name + "/shape"
                                 : "geometry/" + specs[clash->body].name + "/corner",
        "overlaps " + specs[clash->other].name, "bodies whose nodes lie at least one spacing apart",
        "two of their nodes are " + format_double(clash->distance) +
            " m apart, h = " + format_double(h) + " m");
  if (total * K > std::size_t(std::numeric_limits<std::uint32_t>::max()) * 4)
    throw InvalidParameter("discretization/spacing", format_double(h), "a coarser lattice",
                           "too many bonds");
  active_.assign(total, 1);
  node_body_.assign(total, 0);
  for (std::size_t bi = 0; bi < bodies_.size(); ++bi)
    std::fill_n(node_body_.begin() + std::ptrdiff_t(bodies_[bi].first), bodies_[bi].size(),
                std::uint8_t(bi));
  for (std::size_t bi = 0; bi < bodies_.size(); ++bi) {
    if (!specs[bi].shape) continue;
    const BodyLattice& b = bodies_[bi];
    std::size_t kept = 0;
    for (std::size_t i = b.first; i < b.first + b.size(); ++i) {
      active_[i] = contains(*specs[bi].shape, lattice_position(i)) ? 1 : 0;
      kept += active_[i];
    }
    if (kept == 0)
      throw InvalidParameter(b.name + "/shape", "(no lattice node inside)",
                             "a shape that holds at least one node of the lattice of spacing " +
                                 format_double(h) + " m");
  }
}

std::array<double, 3> Lattice::lattice_position(std::size_t i) const {
  const BodyLattice& b = bodies_[node_body_[i]];
  const std::size_t q = i - b.first, nz = b.n[2], ny = b.n[1];
  const double h = spacing_;
  return {b.origin[0] + double(q / (ny * nz)) * h, b.origin[1] + double((q / nz) % ny) * h,
          b.origin[2] + double(q % nz) * h};
}

void Lattice::perturb(double amp, std::uint64_t seed, int body, double* x, double* y, double* z) {
  perturbations_.push_back({amp, seed, body});
  bool moved = false;
  for (std::size_t i = 0; i < size(); ++i) {
    if (body >= 0 && body_of(i) != body) continue;
    add_perturbation(amp, seed, i, x[i], y[i], z[i]);
    moved = true;
  }
  // |displacement| <= sqrt(3) a per call, and the calls add up (a node may be moved by each)
  if (moved) max_perturbation_ += std::sqrt(3.) * amp;
  perturbed_ = amp > 0.;
}

std::array<double, 3> Lattice::reference_position(std::size_t i) const {
  // the lattice position, then each perturbation in call order: the same expressions as the
  // values perturb left (bit-identical)
  const std::size_t bi = node_body_[i];
  std::array<double, 3> r = lattice_position(i);
  for (const auto& p : perturbations_)
    if (p.body < 0 || std::size_t(p.body) == bi)
      add_perturbation(p.amplitude, p.seed, i, r[0], r[1], r[2]);
  return r;
}

bool Lattice::separates(const SetupCut& c, const std::array<double, 3>& ri,
                        const std::array<double, 3>& rj) {
  const auto& p = c.point;
  const auto& n = c.normal;
  const double si = (ri[0] - p[0]) * n[0] + (ri[1] - p[1]) * n[1] + (ri[2] - p[2]) * n[2];
  const double sj = (rj[0] - p[0]) * n[0] + (rj[1] - p[1]) * n[1] + (rj[2] - p[2]) * n[2];
  // thickness 0: the plane test of break_bonds_crossing_plane (s < 0 is one side)
  const bool same_side = c.half > 0
                             ? (si >= c.half && sj >= c.half) || (si <= -c.half && sj <= -c.half)
                             : (si < 0) == (sj < 0);
  if (same_side || !c.extent) return !same_side;
  // a bounded crack: where the segment meets the plane (the point nearest it for a bond that
  // only touches the slab) must lie inside the extent
  const double t = si == sj ? 0.5 : std::clamp(si / (si - sj), 0., 1.);
  const std::array<double, 3> x{ri[0] + t * (rj[0] - ri[0]), ri[1] + t * (rj[1] - ri[1]),
                                ri[2] + t * (rj[2] - ri[2])};
  return contains(*c.extent, x);
}

std::uint8_t Lattice::stencil_state(const BodyLattice& b, const long c[3], std::size_t k) const {
  const auto& o = stencil_.offset[k];
  for (int a = 0; a < 3; ++a)
    if (c[a] + o[a] < 0 || c[a] + o[a] >= long(b.n[a])) return bond_absent;
  return bond_intact;
}

} // namespace periscale::peridynamics

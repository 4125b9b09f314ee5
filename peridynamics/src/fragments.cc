// The measurements of fragments and spall (measurements.h): connected pieces over intact bonds
// (serial or across the ranks), the connectivity, rear-ejection and damage-plane criteria.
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

namespace {
struct UnionFind {
  std::vector<std::size_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::size_t find(std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  }
  void unite(std::size_t a, std::size_t b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// One rank: union-find over every node's intact bonds.
std::vector<std::size_t> serial_labels(const System& s) {
  const std::size_t N = s.size(), K = s.stencil_size();
  UnionFind uf(N);
  for (const auto& b : s.bodies())
    for (std::size_t i = b.first; i < b.first + b.size(); ++i)
      for (std::size_t k = 0; k < K; ++k)
        if (s.bond_state[s.bond_slot(i, k)] == bond_intact)
          uf.unite(i, std::size_t(std::int64_t(i) + b.linear_offset[k]));
  std::vector<std::size_t> label(N, SIZE_MAX);
  for (std::size_t i = 0; i < N; ++i)
    if (s.active(i)) label[i] = uf.find(i);
  return label;
}

// Under distribute(): each rank holds the bond states of its bond window, exact in its owned
// rows. (1) A union-find over the window joins the intact bonds of the owned nodes (their far
// ends lie within R slabs, inside the window); unite keeps the smaller index as root, so a
// local root is the smallest node of its local piece. (2) Every rank contributes pairs (node,
// local root): for the halo nodes its owned nodes reach, and for its own nodes within R slabs
// of either end of its slabs in each body (the only ones another rank's bonds reach). Those
// pairs, gathered on every rank, are joined in a second union-find (again smallest first), so
// that a piece spread over ranks gets the smallest node of the whole piece, as on one rank.
// Returns the own nodes' labels (node i at [i - owned_nodes()[0]]).
std::vector<std::size_t> distributed_owned_labels(const System& s) {
  const std::size_t K = s.stencil_size();
  const auto own = s.owned_nodes();
  const auto win = s.bond_window();
  std::size_t R = 0;
  for (const auto& o : s.stencil().offset) R = std::max(R, std::size_t(std::abs(o[0])));
  UnionFind uf(win[1] - win[0]);
  std::vector<std::uint8_t> reached(win[1] - win[0], 0);
  for (const auto& b : s.bodies())
    for (std::size_t i = std::max(own[0], b.first); i < std::min(own[1], b.first + b.size()); ++i)
      for (std::size_t k = 0; k < K; ++k)
        if (s.bond_state[s.bond_slot(i, k)] == bond_intact) {
          const std::size_t j = std::size_t(std::int64_t(i) + b.linear_offset[k]);
          uf.unite(i - win[0], j - win[0]);
          reached[j - win[0]] = 1;
        }
  std::vector<std::uint64_t> pairs; // node, local root
  auto add = [&](std::size_t x) {
    pairs.push_back(x);
    pairs.push_back(uf.find(x - win[0]) + win[0]);
  };
  for (std::size_t x = win[0]; x < win[1]; ++x)
    if ((x < own[0] || x >= own[1]) && reached[x - win[0]]) add(x);
  for (const auto& b : s.bodies()) {
    const std::size_t lo = std::max(own[0], b.first), hi = std::min(own[1], b.first + b.size());
    if (lo >= hi) continue;
    const std::size_t edge = R * b.n[1] * b.n[2];
    for (std::size_t x = lo; x < hi; ++x)
      if (x < lo + edge || x + edge >= hi) add(x);
  }
  const std::vector<std::uint64_t> all = s.domain().all_gather(pairs);
  std::vector<std::uint64_t> ids(all);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  auto id_of = [&](std::uint64_t v) {
    return std::size_t(std::lower_bound(ids.begin(), ids.end(), v) - ids.begin());
  };
  UnionFind global(ids.size()); // ids sorted: the smallest index is the smallest node
  for (std::size_t p = 0; p < all.size(); p += 2) global.unite(id_of(all[p]), id_of(all[p + 1]));
  std::vector<std::size_t> label(own[1] - own[0], SIZE_MAX);
  for (std::size_t i = own[0]; i < own[1]; ++i) {
    if (!s.active(i)) continue;
    const std::uint64_t r = uf.find(i - win[0]) + win[0];
    const auto it = std::lower_bound(ids.begin(), ids.end(), r);
    label[i - own[0]] =
        it != ids.end() && *it == r ? ids[global.find(std::size_t(it - ids.begin()))] : r;
  }
  return label;
}

// Sums per piece, keyed by label: `width` doubles per piece over this rank's own nodes in index
// order (add(i, row, fresh) adds node i to its piece's row; fresh: the piece's first node).
// Under distribute() the table runs along the ranks in rank order, each rank continuing the sums
// the ranks before it left, so every sum is the one-rank sum bit for bit, and the whole table
// (ascending by label) ends on every rank. Only the pieces travel, never a per-node array.
using PieceTable = std::map<std::uint64_t, std::vector<double>>;
template <class Add>
PieceTable piece_sums(const System& s, const std::vector<std::size_t>& owned_label,
                      std::size_t width, Add&& add) {
  PieceTable t;
  const Domain& d = s.domain();
  const bool many = s.ranks() > 1;
  const int rank = s.rank(), last = s.ranks() - 1;
  std::vector<std::uint64_t> key;
  std::vector<double> value;
  auto unpack = [&] {
    for (std::size_t p = 0; p < key.size(); ++p)
      t.emplace_hint(t.end(), key[p],
                     std::vector<double>(value.begin() + std::ptrdiff_t(p * width),
                                         value.begin() + std::ptrdiff_t((p + 1) * width)));
  };
  auto pack = [&] {
    key.clear();
    value.clear();
    for (const auto& [k, row] : t) {
      key.push_back(k);
      value.insert(value.end(), row.begin(), row.end());
    }
  };
  auto transfer = [&](auto&& move) { // count, keys, values
    std::uint64_t n = key.size();
    move(&n, 1);
    key.resize(n);
    value.resize(n * width);
    move(key.data(), n);
    move(value.data(), n * width);
  };
  constexpr int tag = 14;
  if (many && rank > 0) {
    transfer([&](auto* v, std::size_t n) { d.receive(v, n, rank - 1, tag); });
    unpack();
  }
  const auto own = s.owned_nodes();
  for (std::size_t i = own[0]; i < own[1]; ++i) {
    const std::size_t l = owned_label[i - own[0]];
    if (l == SIZE_MAX) continue;
    auto [it, fresh] = t.try_emplace(l, width, 0.);
    add(i, it->second.data(), fresh);
  }
  if (many) {
    pack();
    if (rank < last) transfer([&](auto* v, std::size_t n) { d.send(v, n, rank + 1, tag); });
    transfer([&](auto* v, std::size_t n) { d.broadcast(v, n, last); });
    if (rank < last) {
      t.clear();
      unpack();
    }
  }
  return t;
}
} // namespace

std::vector<std::size_t> owned_fragment_labels(const System& s) {
  if (!s.bond_states_allocated())
    throw std::logic_error("fragment_labels reads the bond states: after System::finalize()");
  return s.ranks() > 1 ? distributed_owned_labels(s) : serial_labels(s);
}

std::vector<std::size_t> fragment_labels(const System& s) {
  auto mine = owned_fragment_labels(s);
  if (s.ranks() == 1) return mine;
  // owned ranges are consecutive in rank order
  const auto own = s.owned_nodes();
  static_assert(sizeof(std::size_t) == sizeof(std::uint64_t));
  std::vector<std::size_t> label(s.size(), SIZE_MAX);
  std::copy(mine.begin(), mine.end(), label.begin() + std::ptrdiff_t(own[0]));
  s.domain().all_gather_nodes(label.data());
  return label;
}

SpallResult detect_spall(const System& s, const std::vector<std::size_t>& initial, int body,
                         double rear_x, double frac) {
  const auto own = s.owned_nodes();
  // every node's initial labels, or the own nodes' only (the first own node at 0)
  if (initial.size() != s.size() && initial.size() != own[1] - own[0])
    throw std::invalid_argument("detect_spall: " + std::to_string(initial.size()) +
                                " initial labels, not one per node (" + std::to_string(s.size()) +
                                ") nor per owned node (" + std::to_string(own[1] - own[0]) + ")");
  const std::size_t l0 = initial.size() == s.size() ? 0 : own[0];
  // per current piece (ordered by label: deterministic): mass, x-momentum, touches the rear
  // face, the initial piece it lies in (bonds only break: a current piece lies inside one)
  const auto pieces =
      piece_sums(s, owned_fragment_labels(s), 4, [&](std::size_t i, double* p, bool) {
        if (s.body_of(i) != body) return;
        const double m = s.node_mass(i);
        p[0] += m;
        p[1] += m * s.vx[s.kinematic_slot(i)];
        if (s.reference_position(i)[0] >= rear_x) p[2] = 1.;
        p[3] = double(initial[i - l0]); // exact: labels < 2^53
      });
  double body_mass = 0.; // the one-rank order: every node of the body in index order
  s.sum_along_ranks(&body_mass, 1, [&](double* a) {
    for (std::size_t i = own[0]; i < own[1]; ++i)
      if (s.active(i) && s.body_of(i) == body) *a += s.node_mass(i);
  });
  std::map<double, double> largest; // per initial piece: its largest current piece
  for (const auto& [l, p] : pieces)
    if (p[0] > 0.) largest[p[3]] = std::max(largest[p[3]], p[0]);
  SpallResult r;
  double px = 0.;
  for (const auto& [l, p] : pieces) {
    if (p[0] == 0. || p[2] == 0. || p[0] < frac * body_mass || p[0] >= largest[p[3]]) continue;
    r.spalled = true;
    ++r.pieces;
    r.mass += p[0];
    px += p[1];
  }
  if (r.mass > 0) r.velocity_x = px / r.mass;
  return r;
}

std::vector<Fragment> find_fragments(const System& s, double rear_x) {
  // per piece, in the order of its first node (= its label): nodes, mass, mass-weighted
  // position and velocity, body, touches the rear face; each rank its own nodes (piece_sums)
  enum { nodes, mass, cx, cy, cz, ux, uy, uz, body, rear, width };
  const auto table =
      piece_sums(s, owned_fragment_labels(s), width, [&](std::size_t i, double* f, bool fresh) {
        if (fresh) f[body] = double(s.body_of(i));
        const double m = s.node_mass(i);
        const std::size_t w = s.kinematic_slot(i);
        f[nodes] += 1.;
        f[mass] += m;
        f[cx] += m * s.px[w];
        f[cy] += m * s.py[w];
        f[cz] += m * s.pz[w];
        f[ux] += m * s.vx[w];
        f[uy] += m * s.vy[w];
        f[uz] += m * s.vz[w];
        if (f[body] == double(s.body_of(i)) && s.reference_position(i)[0] >= rear_x) f[rear] = 1.;
      });
  std::vector<Fragment> frags;
  frags.reserve(table.size());
  for (const auto& [l, f] : table) {
    Fragment& g = frags.emplace_back();
    g.nodes = std::size_t(f[nodes]);
    g.mass = f[mass];
    g.body = int(f[body]);
    g.touches_rear_face = f[rear] != 0.;
    for (int a = 0; a < 3; ++a) {
      g.centroid[std::size_t(a)] = f[cx + a] / g.mass;
      g.velocity[std::size_t(a)] = f[ux + a] / g.mass;
    }
  }
  std::stable_sort(frags.begin(), frags.end(),
                   [](const Fragment& a, const Fragment& b) { return a.mass > b.mass; });
  return frags;
}

bool spalled(const std::vector<Fragment>& frags, int body, double body_mass, double frac) {
  bool largest_seen = false;
  for (const auto& f : frags) {
    if (f.body != body) continue;
    if (!largest_seen) {
      largest_seen = true;
      continue;
    }
    if (f.touches_rear_face && f.mass >= frac * body_mass) return true;
  }
  return false;
}

namespace {
// The k-th smallest (0-based) of the values that all ranks of comm hold together (non-negative
// and finite): a bisection over the bit patterns, whose order is that of the values, with the
// count of values at or below the midpoint all-reduced. Exactly the value a sort of all of them
// on one rank gives; 63 small all-reduces.
double kth_smallest(const std::vector<double>& mine, std::uint64_t k, const Domain& d) {
  std::vector<std::uint64_t> bits(mine.size());
  for (std::size_t q = 0; q < mine.size(); ++q) std::memcpy(&bits[q], &mine[q], sizeof(double));
  std::uint64_t lo = 0, hi = 0x7FF0000000000000ull; // +0 .. +inf
  while (lo < hi) {
    const std::uint64_t mid = lo + (hi - lo) / 2;
    std::uint64_t c = 0;
    for (auto b : bits) c += b <= mid;
    c = d.sum(c);
    if (c >= k + 1)
      hi = mid;
    else
      lo = mid + 1;
  }
  double v = 0.;
  std::memcpy(&v, &lo, sizeof v);
  return v;
}
} // namespace

RearEjection rear_ejection(const System& s, int body, double rear_fraction, double excess) {
  // Each rank its own nodes of the body (their velocities are exact there): the median by
  // kth_smallest, the masses by running sums passed along the ranks in rank order (each adds
  // its nodes in index order), so that every value is the one-rank value bit for bit and no
  // velocities are gathered.
  const auto& b = s.bodies().at(std::size_t(body));
  const double h = s.options().spacing;
  const double x_rear = b.origin[0] - 0.5 * h + (1. - rear_fraction) * double(b.n[0]) * h;
  const auto own = s.owned_nodes();
  const std::size_t lo = std::max(own[0], b.first), hi = std::min(own[1], b.first + b.size());
  const bool many = s.ranks() > 1;
  const Domain& d = s.domain();
  std::vector<double> speed;
  speed.reserve(hi > lo ? hi - lo : 0);
  for (std::size_t i = lo; i < hi; ++i)
    if (s.active(i)) {
      const auto v = s.velocity(i);
      speed.push_back(std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
    }
  RearEjection r;
  r.time = s.time();
  std::uint64_t n = speed.size();
  n = d.sum(n);
  if (n == 0) return r;
  if (many) {
    r.bulk_speed = kth_smallest(speed, n / 2, d);
  } else {
    std::vector<double> sorted = speed;
    std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2),
                     sorted.end());
    r.bulk_speed = sorted[sorted.size() / 2];
  }
  double acc[3] = {0., 0., 0.}; // body mass, fast rear mass, its momentum (speed)
  s.sum_along_ranks(acc, 3, [&](double* a) {
    std::size_t q = 0;
    for (std::size_t i = lo; i < hi; ++i) {
      if (!s.active(i)) continue;
      const double v = speed[q++], m = s.node_mass(i);
      a[0] += m;
      if (v <= r.bulk_speed + excess || s.reference_position(i)[0] < x_rear) continue;
      a[1] += m;
      a[2] += m * v;
    }
  });
  r.mass_fraction = acc[0] > 0 ? acc[1] / acc[0] : 0.;
  if (acc[1] > 0) r.mean_speed = acc[2] / acc[1];
  return r;
}

DamagePlane damage_plane(const System& s, const std::vector<double>& damage, int body,
                         double threshold) {
  const auto& b = s.bodies().at(std::size_t(body));
  const std::size_t nx = b.n[0], slab = b.n[1] * b.n[2];
  const double h = s.options().spacing;
  // per slab: damage sum, active nodes, mass, x-momentum (section_sums); slab-granular
  // ownership, so each slab's sums come whole from one rank, in the one-rank order
  std::vector<double> acc(4 * nx, 0.);
  double *dsum = acc.data(), *count = dsum + nx, *m = count + nx, *mv = m + nx;
  const auto own = s.owned_nodes();
  // every node's damage, or the own nodes' only (the first own node at 0); checked before the
  // collective sums
  if (damage.size() != s.size() && damage.size() != own[1] - own[0])
    throw std::invalid_argument("damage_plane: " + std::to_string(damage.size()) +
                                " damage values, not one per node (" + std::to_string(s.size()) +
                                ") nor per owned node (" + std::to_string(own[1] - own[0]) + ")");
  const std::size_t d0 = damage.size() == s.size() ? 0 : own[0];
  detail::section_sums(s, body, nullptr, m, mv);
  for (std::size_t ix = 0; ix < nx; ++ix) {
    const std::size_t i0 = b.first + ix * slab;
    if (i0 < own[0] || i0 >= own[1]) continue;
    for (std::size_t q = 0; q < slab; ++q) {
      const std::size_t i = i0 + q;
      if (!s.active(i)) continue;
      dsum[ix] += damage[i - d0];
      count[ix] += 1.;
    }
  }
  // the other ranks add exact zeros
  s.domain().sum_of_exclusive(acc.data(), acc.size());
  DamagePlane p;
  // prefix sums of momentum and mass ahead of each slab
  std::vector<double> m_ahead(nx + 1, 0.), p_ahead(nx + 1, 0.);
  for (std::size_t ix = 0; ix < nx; ++ix) {
    m_ahead[ix + 1] = m_ahead[ix] + m[ix];
    p_ahead[ix + 1] = p_ahead[ix] + mv[ix];
  }
  for (std::size_t ix = nx - 1; ix >= nx / 2 && ix > 0; --ix) {
    if (count[ix] == 0.) continue;
    const double d = dsum[ix] / count[ix];
    if (d < threshold) continue;
    const double mb = m_ahead[nx] - m_ahead[ix + 1], pb = p_ahead[nx] - p_ahead[ix + 1];
    const double ma = m_ahead[ix], pa = p_ahead[ix];
    if (mb <= 0. || ma <= 0.) continue;
    const double open = pb / mb - pa / ma;
    if (open <= 0.) continue;
    p.found = true;
    p.x = b.origin[0] + double(ix) * h;
    p.thickness = b.origin[0] - 0.5 * h + double(nx) * h - p.x;
    p.damage = d;
    p.opening_speed = open;
    break;
  }
  return p;
}

} // namespace periscale::peridynamics

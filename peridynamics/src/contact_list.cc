#include "periscale/peridynamics/contact_list.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace periscale::peridynamics {

namespace {
constexpr double inf = std::numeric_limits<double>::infinity();
}

void ContactList::build(const ContactSearch& in) {
  in_ = in;
  bin_nodes();
  mark_moved();
  search();
  assemble();
}

std::int64_t ContactList::cell_of(double x, int a) const {
  return std::clamp<std::int64_t>(std::int64_t((x - lo_[a]) / cell_), 0, nc_[a] - 1);
}

void ContactList::bin_nodes() {
  // (indices s run over the candidates, node(s) is the node)
  M_ = in_.candidates ? in_.candidate_count : in_.nodes;
  const std::size_t M = M_;
  cell_ = in_.max_distance + in_.skin;
  double hi[3] = {-inf, -inf, -inf};
  lo_[0] = lo_[1] = lo_[2] = inf;
  for (std::size_t s = 0; s < M; ++s) {
    const std::size_t i = node(s);
    if (!in_.active[i]) continue;
    const auto x = position(s, i);
    for (int a = 0; a < 3; ++a) lo_[a] = std::min(lo_[a], x[a]), hi[a] = std::max(hi[a], x[a]);
  }
  for (int a = 0; a < 3; ++a)
    nc_[a] = std::max<std::int64_t>(1, std::int64_t((hi[a] - lo_[a]) / cell_) + 1);
  cells_ = double(nc_[0]) * nc_[1] * nc_[2];
  node_key_.resize(M);
  for (std::size_t s = 0; s < M; ++s) {
    const std::size_t i = node(s);
    const auto x = position(s, i);
    node_key_[s] = in_.active[i] ? key(cell_of(x[0], 0), cell_of(x[1], 1), cell_of(x[2], 2))
                                 : std::numeric_limits<std::uint64_t>::max();
  }
  dense_ = cells_ <= 8. * double(M) + 1024.;
  order_.clear();
  sorted_keys_.clear();
  if (dense_) {
    cell_start_.assign(std::size_t(cells_) + 1, 0);
    for (std::size_t s = 0; s < M; ++s)
      if (in_.active[node(s)]) ++cell_start_[node_key_[s] + 1];
    for (std::size_t c = 0; c < std::size_t(cells_); ++c) cell_start_[c + 1] += cell_start_[c];
    order_.resize(cell_start_.back());
    fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t s = 0; s < M; ++s)
      if (in_.active[node(s)]) order_[fill_[node_key_[s]]++] = std::uint32_t(s);
  } else {
    for (std::size_t s = 0; s < M; ++s)
      if (in_.active[node(s)]) order_.push_back(std::uint32_t(s));
    std::stable_sort(order_.begin(), order_.end(),
                     [&](std::uint32_t x, std::uint32_t y) { return node_key_[x] < node_key_[y]; });
    for (auto i : order_) sorted_keys_.push_back(node_key_[i]);
    // occupied cells in an open-addressing hash table (key -> run in order_)
    ukey_.clear();
    ustart_.clear();
    for (std::size_t q = 0; q < sorted_keys_.size(); ++q)
      if (q == 0 || sorted_keys_[q] != sorted_keys_[q - 1]) {
        ukey_.push_back(sorted_keys_[q]);
        ustart_.push_back(std::uint32_t(q));
      }
    ustart_.push_back(std::uint32_t(sorted_keys_.size()));
    table_bits_ = 1;
    while ((std::size_t(1) << table_bits_) < 2 * ukey_.size()) ++table_bits_;
    table_.assign(std::size_t(1) << table_bits_, -1);
    for (std::size_t u = 0; u < ukey_.size(); ++u) {
      std::size_t h = std::size_t((ukey_[u] * 0x9E3779B97F4A7C15ull) >> (64 - table_bits_));
      while (table_[h] >= 0) h = (h + 1) & ((std::size_t(1) << table_bits_) - 1);
      table_[h] = std::int32_t(u);
    }
  }
  // positions in cell order: a run of candidates is contiguous in memory, and its distances
  // are computed in one vectorized loop
  const std::size_t Q = order_.size();
  sx_.resize(Q);
  sy_.resize(Q);
  sz_.resize(Q);
#pragma omp parallel for schedule(static)
  for (std::int64_t q = 0; q < std::int64_t(Q); ++q) {
    const auto x = position(order_[q], node(order_[q]));
    sx_[q] = x[0];
    sy_[q] = x[1];
    sz_[q] = x[2];
  }
}

std::pair<const std::uint32_t*, const std::uint32_t*>
ContactList::cell_range(std::uint64_t c) const {
  if (dense_) return {order_.data() + cell_start_[c], order_.data() + cell_start_[c + 1]};
  const std::size_t mask = (std::size_t(1) << table_bits_) - 1;
  for (std::size_t h = std::size_t((c * 0x9E3779B97F4A7C15ull) >> (64 - table_bits_));;
       h = (h + 1) & mask) {
    const std::int32_t u = table_[h];
    if (u < 0) return {order_.data(), order_.data()}; // empty cell
    if (ukey_[u] == c) return {order_.data() + ustart_[u], order_.data() + ustart_[u + 1]};
  }
}

bool ContactList::same_family(std::size_t i, std::size_t j) const {
  const std::size_t b = in_.node_body[i];
  if (b != in_.node_body[j]) return false;
  const std::size_t f = in_.body_first[b], ny = in_.body_n[3 * b + 1], nz = in_.body_n[3 * b + 2];
  const std::size_t qi = i - f, qj = j - f;
  const long dz = long(qj % nz) - long(qi % nz);
  const long dy = long((qj / nz) % ny) - long((qi / nz) % ny);
  const long dx = long(qj / (ny * nz)) - long(qi / (ny * nz));
  return dx * dx + dy * dy + dz * dz <= long(m2_);
}

void ContactList::mark_moved() {
  // A pair of one body outside each other's family starts at least sqrt(m2 + 1) h apart on the
  // lattice, less twice the largest perturbation; it can come within reach only if the two ends
  // moved relative to each other by the rest (the margin), so at least one of them moved by half
  // the margin from the centre c of the body's displacement box. Only such "moved" nodes, nodes
  // in a cell next to one, and nodes near another body need a search, and a pair of two unmoved
  // nodes of one body is never listed. This is exact (the list is the one the full search
  // finds) and skips the search for all but the contact layer while the bodies are intact and
  // not heavily deformed. Both skips hold for any centre c (|du_i - du_j| <= |du_i - c| +
  // |du_j - c|), so for the candidates' own displacement box too, and the boxes of the other
  // bodies need only the candidates (which hold every node within reach of a searched one).
  const std::size_t M = M_, nb = in_.bodies;
  const double h = in_.spacing;
  reach2_ = (in_.max_distance + in_.skin) * (in_.max_distance + in_.skin);
  m2_ = int(std::floor(in_.horizon_factor * in_.horizon_factor * (1 + 1e-12)));
  box_.assign(nb, {inf, inf, inf, -inf, -inf, -inf});
  std::vector<std::array<double, 6>> ubox = box_;
  for (std::size_t s = 0; s < M; ++s) {
    const std::size_t i = node(s);
    if (!in_.active[i]) continue;
    auto& bb = box_[in_.node_body[i]];
    auto& ub = ubox[in_.node_body[i]];
    const auto x = position(s, i);
    const auto r = reference(s, i);
    const double u[3] = {x[0] - r[0], x[1] - r[1], x[2] - r[2]};
    for (int a = 0; a < 3; ++a) {
      bb[a] = std::min(bb[a], x[a]), bb[3 + a] = std::max(bb[3 + a], x[a]);
      ub[a] = std::min(ub[a], u[a]), ub[3 + a] = std::max(ub[3 + a], u[a]);
    }
  }
  const double margin =
      std::sqrt(double(m2_ + 1)) * h - 2. * in_.max_perturbation - std::sqrt(reach2_);
  moved_.assign(M, margin <= 0. ? 1 : 0); // no margin (large perturbations): search everything
  if (margin > 0.) {
#pragma omp parallel for schedule(static)
    for (std::int64_t ss = 0; ss < std::int64_t(M); ++ss) {
      const std::size_t i = node(std::size_t(ss));
      if (!in_.active[i]) continue;
      const auto& ub = ubox[in_.node_body[i]];
      const auto r = reference(std::size_t(ss), i);
      const auto x = position(std::size_t(ss), i);
      const double ux = x[0] - r[0] - 0.5 * (ub[0] + ub[3]);
      const double uy = x[1] - r[1] - 0.5 * (ub[1] + ub[4]);
      const double uz = x[2] - r[2] - 0.5 * (ub[2] + ub[5]);
      moved_[std::size_t(ss)] = 4. * (ux * ux + uy * uy + uz * uz) >= margin * margin;
    }
  }
  // cells holding a moved node (dense layout; the sparse one searches every node of a body
  // that has a moved node)
  body_moved_.assign(nb, 0);
  if (dense_) hot_.assign(std::size_t(cells_), 0);
  for (std::size_t s = 0; s < M; ++s)
    if (in_.active[node(s)] && moved_[s]) {
      body_moved_[in_.node_body[node(s)]] = 1;
      if (dense_) hot_[node_key_[s]] = 1;
    }
}

bool ContactList::near_other_body(std::size_t s, std::size_t i) const {
  const double reach = std::sqrt(reach2_);
  const auto x = position(s, i);
  for (std::size_t bi = 0; bi < in_.bodies; ++bi) {
    if (bi == in_.node_body[i]) continue;
    const auto& bb = box_[bi];
    if (x[0] > bb[0] - reach && x[0] < bb[3] + reach && x[1] > bb[1] - reach &&
        x[1] < bb[4] + reach && x[2] > bb[2] - reach && x[2] < bb[5] + reach)
      return true;
  }
  return false;
}

bool ContactList::needs_search(std::size_t i, std::size_t s, std::int64_t c0, std::int64_t c1,
                               std::int64_t c2) const {
  if (moved_[s] || near_other_body(s, i)) return true;
  if (!body_moved_[in_.node_body[i]]) return false;
  if (!dense_) return true;
  for (std::int64_t a = std::max<std::int64_t>(0, c0 - 1); a <= std::min(nc_[0] - 1, c0 + 1); ++a)
    for (std::int64_t b = std::max<std::int64_t>(0, c1 - 1); b <= std::min(nc_[1] - 1, c1 + 1); ++b)
      for (std::int64_t c = std::max<std::int64_t>(0, c2 - 1); c <= std::min(nc_[2] - 1, c2 + 1);
           ++c)
        if (hot_[key(a, b, c)]) return true;
  return false;
}

void ContactList::search() {
  // One pass: each thread collects its (static, contiguous) range of nodes into its own buffer;
  // the buffers are then joined in thread order, which is node order.
  const double skin = in_.skin, dmax = in_.max_distance, df = in_.distance_factor;
  const int nt = omp_get_max_threads();
  partners_.resize(std::size_t(nt));
  partner_distance_.resize(std::size_t(nt));
  for (auto& v : partners_) v.clear(); // (a thread the runtime did not start adds nothing)
  for (auto& v : partner_distance_) v.clear();
  const std::uint32_t* ord = order_.data();
  const std::int64_t i0 = std::int64_t(in_.search_begin), i1 = std::int64_t(in_.search_end);
  count_.assign(std::size_t(i1 - i0), 0);
  // candidate index of a searched node (the candidates start with the searched nodes)
  const std::int64_t s_of = in_.candidates ? i0 : 0;
#pragma omp parallel num_threads(nt)
  {
    auto& mine = partners_[std::size_t(omp_get_thread_num())];
    auto& mine_d = partner_distance_[std::size_t(omp_get_thread_num())];
    mine.clear();
    mine_d.clear();
    std::vector<double> r2buf;
#pragma omp for schedule(static)
    for (std::int64_t ii = i0; ii < i1; ++ii) {
      const std::size_t i = std::size_t(ii), si = std::size_t(ii - s_of);
      if (!in_.active[i]) continue;
      const std::size_t begin = mine.size();
      const auto x = position(si, i);
      const double xi = x[0], yi = x[1], zi = x[2];
      const std::int64_t c0 = cell_of(xi, 0), c1 = cell_of(yi, 1), c2 = cell_of(zi, 2);
      if (!needs_search(i, si, c0, c1, c2)) continue;
      const bool i_moved = moved_[si] != 0;
      const auto ri = reference(si, i);
      for (std::int64_t a = std::max<std::int64_t>(0, c0 - 1); a <= std::min(nc_[0] - 1, c0 + 1);
           ++a)
        for (std::int64_t b = std::max<std::int64_t>(0, c1 - 1); b <= std::min(nc_[1] - 1, c1 + 1);
             ++b) {
          const std::int64_t cz0 = std::max<std::int64_t>(0, c2 - 1),
                             cz1 = std::min(nc_[2] - 1, c2 + 1);
          // dense: cells (a, b, cz0..cz1) have consecutive keys, one run in cell order;
          // sparse: one run per occupied cell
          for (std::int64_t cz = cz0; cz <= (dense_ ? cz0 : cz1); ++cz) {
            std::size_t q0, q1;
            if (dense_) {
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
            const double* X = sx_.data() + q0;
            const double* Y = sy_.data() + q0;
            const double* Z = sz_.data() + q0;
#pragma omp simd
            for (std::size_t q = 0; q < n; ++q) {
              const double dx = X[q] - xi, dy = Y[q] - yi, dz = Z[q] - zi;
              r2v[q] = dx * dx + dy * dy + dz * dz;
            }
            for (std::size_t q = 0; q < n; ++q) {
              if (r2v[q] >= reach2_) continue;
              const std::uint32_t sj = ord[q0 + q];
              const std::uint32_t j = std::uint32_t(node(sj));
              if (j == i || (!i_moved && !moved_[sj] && in_.node_body[j] == in_.node_body[i]) ||
                  same_family(i, j))
                continue; // family pairs: in the bond kernel; two unmoved: out of reach
              const auto rj = reference(sj, j);
              const double ex = rj[0] - ri[0], ey = rj[1] - ri[1], ez = rj[2] - ri[2];
              const double dij = std::min(df * std::sqrt(ex * ex + ey * ey + ez * ez), dmax);
              if (r2v[q] < (dij + skin) * (dij + skin)) {
                mine.push_back(j);
                mine_d.push_back(dij);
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
      count_[std::size_t(ii - i0)] = std::uint32_t(mine.size() - begin);
    }
  }
}

void ContactList::assemble() {
  const std::size_t n = in_.search_end - in_.search_begin;
  first = in_.search_begin;
  start.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) start[i + 1] = start[i] + count_[i];
  j.clear();
  d.clear();
  if (j.capacity() < start[n]) { // grow with headroom: fresh pages are slow
    j.reserve(start[n] * 5 / 4);
    d.reserve(start[n] * 5 / 4);
  }
  for (std::size_t t = 0; t < partners_.size(); ++t) {
    j.insert(j.end(), partners_[t].begin(), partners_[t].end());
    d.insert(d.end(), partner_distance_[t].begin(), partner_distance_[t].end());
  }
}

} // namespace periscale::peridynamics

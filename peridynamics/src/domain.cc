// The ranks of one distributed system (domain.h): the slab cut and every MPI call the physics
// makes.
#include "periscale/peridynamics/domain.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace periscale::peridynamics {
namespace {
template <class T> MPI_Datatype datatype() {
  if constexpr (std::is_same_v<T, double>)
    return MPI_DOUBLE;
  else if constexpr (std::is_same_v<T, float>)
    return MPI_FLOAT;
  else if constexpr (std::is_same_v<T, int>)
    return MPI_INT;
  else if constexpr (std::is_same_v<T, std::uint8_t>)
    return MPI_UINT8_T;
  else if constexpr (std::is_same_v<T, std::uint32_t>)
    return MPI_UINT32_T;
  else if constexpr (std::is_same_v<T, std::uint64_t> || std::is_same_v<T, std::size_t>)
    return MPI_UINT64_T;
  else
    static_assert(sizeof(T) == 0, "Domain: no MPI datatype for this type");
}

int count_of(std::size_t n) {
  if (n > std::size_t(std::numeric_limits<int>::max()))
    throw std::runtime_error("Domain: a message of " + std::to_string(n) +
                             " values (MPI counts are int)");
  return int(n);
}

template <class T> T reduced(MPI_Comm comm, bool many, T v, MPI_Op op) {
  if (many) MPI_Allreduce(MPI_IN_PLACE, &v, 1, datatype<T>(), op, comm);
  return v;
}
} // namespace

void Domain::set_communicator(MPI_Comm c) {
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) throw std::logic_error("System::distribute needs MPI_Init");
  comm_ = c;
  MPI_Comm_rank(c, &rank_);
  MPI_Comm_size(c, &ranks_);
}

// ---- where the nodes live --------------------------------------------------------------------
void Domain::set_owned(std::size_t begin, std::size_t end, std::vector<std::size_t> owned_slabs) {
  own_begin_ = begin, own_end_ = end;
  slab_own_ = std::move(owned_slabs);
}

std::array<std::size_t, 2> Domain::owned_slabs_and(const std::vector<BodyLattice>& bodies,
                                                   std::size_t margin) const {
  std::size_t lo = std::numeric_limits<std::size_t>::max(), hi = 0;
  for (std::size_t bi = 0; bi < bodies.size(); ++bi) {
    const std::size_t s0 = slab_own_[2 * bi], s1 = slab_own_[2 * bi + 1];
    if (s0 >= s1) continue;
    const auto& b = bodies[bi];
    const std::size_t sl = b.n[1] * b.n[2];
    lo = std::min(lo, b.first + (s0 > margin ? s0 - margin : 0) * sl);
    hi = std::max(hi, b.first + std::min(b.n[0], s1 + margin) * sl);
  }
  if (lo >= hi) lo = hi = own_begin_; // a rank without slabs
  return {lo, hi};
}

std::size_t Domain::ghost_slot(std::size_t i) const {
  const auto it = std::lower_bound(ghost_.begin(), ghost_.end(), std::uint32_t(i));
  if (it == ghost_.end() || *it != i)
    throw std::logic_error("System: rank " + std::to_string(rank_) + " holds no position of node " +
                           std::to_string(i) + " (neither in its property window [" +
                           std::to_string(property_lo_) + ", " +
                           std::to_string(property_lo_ + property_stride_) +
                           ") nor a ghost: share_nodes makes one)");
  return property_stride_ + std::size_t(it - ghost_.begin());
}

void Domain::set_ghosts(std::vector<std::uint32_t> g,
                        std::initializer_list<std::vector<double>*> kinematic) {
  if (g == ghost_) return;
  const std::size_t W = property_stride_;
  for (auto* v : kinematic) {
    const std::vector<double> old(v->begin() + std::ptrdiff_t(W), v->end());
    v->resize(W + g.size());
    for (std::size_t q = 0; q < g.size(); ++q) {
      const auto it = std::lower_bound(ghost_.begin(), ghost_.end(), g[q]);
      (*v)[W + q] = it != ghost_.end() && *it == g[q] ? old[std::size_t(it - ghost_.begin())] : NAN;
    }
  }
  ghost_ = std::move(g);
}

void Domain::plan_halo(const std::vector<std::uint32_t>& need) {
  const std::size_t P = std::size_t(ranks_);
  recv_nodes_.assign(P, {});
  for (const std::uint32_t i : need) recv_nodes_[std::size_t(owner_of(i))].push_back(i);
  send_nodes_ = exchange(recv_nodes_); // each owner learns what to send
  recv_count_.assign(P, 0), send_count_.assign(P, 0);
  std::size_t sent = 0;
  for (std::size_t q = 0; q < P; ++q) {
    recv_count_[q] = recv_nodes_[q].size(), send_count_[q] = send_nodes_[q].size();
    sent += send_count_[q];
  }
  refresh_received_slots();
  recv_buf_.resize(3 * recv_slot_.size());
  send_buf_.resize(3 * sent);
}

void Domain::refresh_received_slots() {
  recv_slot_.clear(); // (every received node is held: window or ghost)
  for (const auto& r : recv_nodes_)
    for (const std::uint32_t i : r) recv_slot_.push_back(std::uint32_t(slot(i)));
}

void Domain::exchange_positions(double* px, double* py, double* pz) {
  // packed x, y, z per node, one message per peer
  double* buf = send_buf_.data();
  for (const auto& snd : send_nodes_)
    for (const std::uint32_t i : snd) {
      const std::size_t w = slot(i);
      buf[0] = px[w], buf[1] = py[w], buf[2] = pz[w];
      buf += 3;
    }
  exchange_halo(recv_count_, recv_buf_.data(), send_count_, send_buf_.data(), 3);
  for (std::size_t n = 0; n < recv_slot_.size(); ++n) { // (rank after rank, as received)
    const std::size_t w = recv_slot_[n];
    px[w] = recv_buf_[3 * n];
    py[w] = recv_buf_[3 * n + 1];
    pz[w] = recv_buf_[3 * n + 2];
  }
}

bool Domain::share_nodes(const std::vector<std::size_t>& nodes,
                         const std::array<std::vector<double>*, 6>& kin) {
  // a listed node beyond the window becomes a ghost, for good
  std::vector<std::uint32_t> add;
  for (auto i : nodes)
    if (!in_property_window(i) &&
        !std::binary_search(shared_ghost_.begin(), shared_ghost_.end(), std::uint32_t(i)))
      add.push_back(std::uint32_t(i));
  if (!add.empty()) {
    shared_ghost_.insert(shared_ghost_.end(), add.begin(), add.end());
    std::sort(shared_ghost_.begin(), shared_ghost_.end());
    shared_ghost_.erase(std::unique(shared_ghost_.begin(), shared_ghost_.end()),
                        shared_ghost_.end());
    std::vector<std::uint32_t> g;
    std::set_union(ghost_.begin(), ghost_.end(), shared_ghost_.begin(), shared_ghost_.end(),
                   std::back_inserter(g));
    set_ghosts(std::move(g), {kin[0], kin[1], kin[2], kin[3], kin[4], kin[5]});
    refresh_received_slots(); // (the exchange itself is unchanged)
  }
  // each owner's listed nodes in list order, 6 values each, gathered in rank order
  const std::size_t P = std::size_t(ranks_);
  std::vector<int> count(P, 0), offset(P, 0);
  for (auto i : nodes) count[std::size_t(owner_of(i))] += 6;
  for (std::size_t q = 1; q < P; ++q) offset[q] = offset[q - 1] + count[q - 1];
  std::vector<double> mine;
  for (auto i : nodes)
    if (owns(i)) {
      const std::size_t s = slot(i);
      for (int a = 0; a < 6; ++a) mine.push_back((*kin[std::size_t(a)])[s]);
    }
  const std::vector<double> all = all_gather(mine);
  std::vector<int> at = offset;
  for (auto i : nodes) {
    int& o = at[std::size_t(owner_of(i))];
    const double* v = all.data() + o;
    o += 6;
    const std::size_t s = slot(i);
    for (int a = 0; a < 6; ++a) (*kin[std::size_t(a)])[s] = v[a];
  }
  return !add.empty();
}

// ---- ownership ------------------------------------------------------------------------------
std::vector<std::size_t> Domain::balance_slabs(const SlabCosts& c) const {
  const std::size_t S = c.work.size(), P = std::size_t(ranks_), R = c.R;
  std::vector<double> prefix(S + 1, 0.);
  for (std::size_t g = 0; g < S; ++g) prefix[g + 1] = prefix[g] + c.work[g];
  // recomputed work of a rank whose first slab is g
  auto recomputed = [&](std::size_t g) {
    double e = 0.;
    for (std::size_t m = 1; m <= R && m <= g; ++m)
      if (c.body[g - m] == c.body[g]) e += c.reach[(g - m) * (R + 1) + m];
    return e;
  };
  std::vector<std::size_t> cut(P + 1, S); // first slab of each rank
  cut[0] = 0;
  {
    // equal shares of the work first ...
    double acc = 0.;
    std::size_t r = 1;
    for (std::size_t g = 0; g < S && r < P; ++g) {
      while (r < P && acc >= prefix[S] * double(r) / double(P)) cut[r++] = g;
      acc += c.work[g];
    }
  }
  auto cost = [&](std::size_t q) { // rank q's work, recomputation included
    const std::size_t a = cut[q], e = cut[q + 1];
    if (a >= e) return 0.;
    return prefix[e] - prefix[a] + (q > 0 ? recomputed(a) : 0.);
  };
  // ... then each cut moved between its neighbours (domain.h)
  for (int sweep = 0; sweep < 8; ++sweep) {
    bool moved = false;
    for (std::size_t r = 1; r < P; ++r) {
      if (cut[r - 1] + 1 >= cut[r + 1]) continue; // keep every rank at least one slab
      const std::size_t was = cut[r];
      std::size_t best = was;
      double best_cost = std::max(cost(r - 1), cost(r));
      for (std::size_t g = cut[r - 1] + 1; g < cut[r + 1]; ++g) {
        cut[r] = g;
        const double cg = std::max(cost(r - 1), cost(r));
        if (cg < best_cost) best_cost = cg, best = g;
      }
      cut[r] = best;
      moved = moved || best != was;
    }
    if (!moved) break;
  }
  return cut;
}

void Domain::set_node_ranges(std::vector<int> first_node, std::vector<int> node_count) {
  node_offset_ = std::move(first_node);
  node_count_ = std::move(node_count);
}

int Domain::owner_of(std::size_t node) const {
  return int(std::upper_bound(node_offset_.begin(), node_offset_.end(), int(node)) -
             node_offset_.begin()) -
         1;
}

// ---- reductions -----------------------------------------------------------------------------
double Domain::min(double v) const {
  return reduced<double>(comm_, distributed(), v, MPI_MIN);
}
double Domain::max(double v) const {
  return reduced<double>(comm_, distributed(), v, MPI_MAX);
}
std::int64_t Domain::min(std::int64_t v) const {
  if (distributed()) MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_INT64_T, MPI_MIN, comm_);
  return v;
}
std::uint64_t Domain::sum(std::uint64_t v) const {
  return reduced<std::uint64_t>(comm_, distributed(), v, MPI_SUM);
}
bool Domain::all(bool v) const {
  return reduced<int>(comm_, distributed(), v ? 1 : 0, MPI_LAND) != 0;
}
bool Domain::any(bool v) const {
  return reduced<int>(comm_, distributed(), v ? 1 : 0, MPI_LOR) != 0;
}
void Domain::min(double* v, std::size_t n) const {
  if (distributed()) MPI_Allreduce(MPI_IN_PLACE, v, count_of(n), MPI_DOUBLE, MPI_MIN, comm_);
}
void Domain::max(double* v, std::size_t n) const {
  if (distributed()) MPI_Allreduce(MPI_IN_PLACE, v, count_of(n), MPI_DOUBLE, MPI_MAX, comm_);
}
void Domain::max(std::uint8_t* v, std::size_t n) const {
  if (distributed()) MPI_Allreduce(MPI_IN_PLACE, v, count_of(n), MPI_UINT8_T, MPI_MAX, comm_);
}
void Domain::sum_of_exclusive(double* v, std::size_t n) const {
  if (distributed()) MPI_Allreduce(MPI_IN_PLACE, v, count_of(n), MPI_DOUBLE, MPI_SUM, comm_);
}
void Domain::sum_of_exclusive(float* v, std::size_t n) const {
  if (distributed()) MPI_Allreduce(MPI_IN_PLACE, v, count_of(n), MPI_FLOAT, MPI_SUM, comm_);
}

// ---- data movement --------------------------------------------------------------------------
template <class T> void Domain::broadcast(T* v, std::size_t n, int root) const {
  if (distributed()) MPI_Bcast(v, count_of(n), datatype<T>(), root, comm_);
}
template <class T> void Domain::send(const T* v, std::size_t n, int to, int tag) const {
  MPI_Send(v, count_of(n), datatype<T>(), to, tag, comm_);
}
template <class T> void Domain::receive(T* v, std::size_t n, int from, int tag) const {
  MPI_Recv(v, count_of(n), datatype<T>(), from, tag, comm_, MPI_STATUS_IGNORE);
}

template <class T> std::vector<T> Domain::all_gather(const std::vector<T>& mine) const {
  if (!distributed()) return mine;
  const std::size_t P = std::size_t(ranks_);
  std::vector<int> count(P), offset(P, 0);
  const int n = count_of(mine.size());
  MPI_Allgather(&n, 1, MPI_INT, count.data(), 1, MPI_INT, comm_);
  for (std::size_t r = 1; r < P; ++r) offset[r] = offset[r - 1] + count[r - 1];
  std::vector<T> all(std::size_t(offset.back() + count.back()));
  MPI_Allgatherv(mine.data(), n, datatype<T>(), all.data(), count.data(), offset.data(),
                 datatype<T>(), comm_);
  return all;
}

template <class T> std::vector<T> Domain::gather(const std::vector<T>& mine, int root) const {
  if (!distributed()) return mine;
  const std::size_t P = std::size_t(ranks_);
  std::vector<int> count(P), offset(P, 0);
  const int n = count_of(mine.size());
  MPI_Gather(&n, 1, MPI_INT, count.data(), 1, MPI_INT, root, comm_);
  for (std::size_t r = 1; r < P; ++r) offset[r] = offset[r - 1] + count[r - 1];
  std::vector<T> all(rank_ == root ? std::size_t(offset.back() + count.back()) : 0);
  MPI_Gatherv(mine.data(), n, datatype<T>(), all.data(), count.data(), offset.data(), datatype<T>(),
              root, comm_);
  return all;
}

template <class T> void Domain::all_gather_nodes(T* data) const {
  if (!distributed()) return;
  MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_DATATYPE_NULL, data, node_count_.data(), node_offset_.data(),
                 datatype<T>(), comm_);
}

template <class T>
std::vector<std::vector<T>> Domain::exchange(const std::vector<std::vector<T>>& to_rank) const {
  if (!distributed()) return to_rank;
  const std::size_t P = std::size_t(ranks_);
  std::vector<int> sc(P), rc(P), sd(P), rd(P);
  std::vector<T> out;
  for (std::size_t q = 0; q < P; ++q) {
    sd[q] = count_of(out.size());
    sc[q] = count_of(to_rank[q].size());
    out.insert(out.end(), to_rank[q].begin(), to_rank[q].end());
  }
  MPI_Alltoall(sc.data(), 1, MPI_INT, rc.data(), 1, MPI_INT, comm_);
  int total = 0;
  for (std::size_t q = 0; q < P; ++q) rd[q] = total, total += rc[q];
  std::vector<T> in(static_cast<std::size_t>(total));
  MPI_Alltoallv(out.data(), sc.data(), sd.data(), datatype<T>(), in.data(), rc.data(), rd.data(),
                datatype<T>(), comm_);
  std::vector<std::vector<T>> from(P);
  for (std::size_t q = 0; q < P; ++q)
    from[q].assign(in.begin() + rd[q], in.begin() + rd[q] + rc[q]);
  return from;
}

void Domain::exchange_halo(const std::vector<std::size_t>& recv_count, double* recv,
                           const std::vector<std::size_t>& send_count, const double* send,
                           std::size_t width) const {
  std::vector<MPI_Request> req;
  req.reserve(2 * std::size_t(ranks_));
  std::size_t ro = 0, so = 0;
  for (int q = 0; q < ranks_; ++q) {
    const std::size_t n = width * recv_count[std::size_t(q)];
    if (n) {
      req.emplace_back();
      MPI_Irecv(recv + ro, count_of(n), MPI_DOUBLE, q, tag_halo, comm_, &req.back());
    }
    ro += n;
  }
  for (int q = 0; q < ranks_; ++q) {
    const std::size_t n = width * send_count[std::size_t(q)];
    if (n) {
      req.emplace_back();
      MPI_Isend(send + so, count_of(n), MPI_DOUBLE, q, tag_halo, comm_, &req.back());
    }
    so += n;
  }
  MPI_Waitall(int(req.size()), req.data(), MPI_STATUSES_IGNORE);
}

#define PERISCALE_DOMAIN_MOVES(T)                                                                  \
  template void Domain::broadcast<T>(T*, std::size_t, int) const;                                  \
  template void Domain::send<T>(const T*, std::size_t, int, int) const;                            \
  template void Domain::receive<T>(T*, std::size_t, int, int) const;                               \
  template std::vector<T> Domain::all_gather<T>(const std::vector<T>&) const;                      \
  template std::vector<T> Domain::gather<T>(const std::vector<T>&, int) const;                     \
  template void Domain::all_gather_nodes<T>(T*) const;                                             \
  template std::vector<std::vector<T>> Domain::exchange<T>(const std::vector<std::vector<T>>&)     \
      const;
PERISCALE_DOMAIN_MOVES(double)
PERISCALE_DOMAIN_MOVES(float)
PERISCALE_DOMAIN_MOVES(std::uint8_t)
PERISCALE_DOMAIN_MOVES(std::uint32_t)
PERISCALE_DOMAIN_MOVES(std::uint64_t)
#undef PERISCALE_DOMAIN_MOVES

} // namespace periscale::peridynamics

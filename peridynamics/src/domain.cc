// The ranks of one distributed system (domain.h): the slab cut and every MPI call the physics
// makes.
#include "periscale/peridynamics/domain.h"

#include <algorithm>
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

Domain::Domain(MPI_Comm c) {
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) throw std::logic_error("System::distribute needs MPI_Init");
  comm_ = c;
  MPI_Comm_rank(c, &rank_);
  MPI_Comm_size(c, &ranks_);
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

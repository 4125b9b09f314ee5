#pragma once
// The ranks of one distributed system: its communicator, which rank owns which nodes, the cut of
// the x-slabs into per-rank runs (balance_slabs), and every collective operation the physics
// needs. Physics code (System, the measurements, the impact driver) calls these, never MPI: the
// MPI calls of the peridynamics library live here and in the checkpoint writer only
// (tests/check_mpi_rooms.sh says so).
//
// What makes the results bit-identical on any rank count is in these operations:
//   - min, max, all, any and integer sums round nothing, so their order does not matter;
//   - sum_along_ranks / pass_round continue one running value rank after rank (rank order = node
//     order), so a floating-point sum or a byte hash is the one-rank value;
//   - gathers concatenate in rank order (= node order).
// One exception is named as such: sum_of_exclusive adds with MPI_SUM, right only where every
// entry has at most one rank that contributes a value other than an exact zero.
#include <mpi.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace periscale::peridynamics {

// Work of each x-slab (in body order) for the slab cut: `work[g]` the bonds the kernel computes
// from slab g, and `reach[g * (R + 1) + m]` (m = 1..R) the part a rank starting m slabs ahead of g
// recomputes (the half-bond kernel's slabs behind a rank), only where both slabs are one body.
struct SlabCosts {
  std::vector<double> work;
  std::vector<double> reach;
  std::vector<std::size_t> body; // body of each slab
  std::size_t R = 0;             // slabs a bond reaches along x
};

class Domain {
public:
  Domain() = default;          // one rank, no MPI
  explicit Domain(MPI_Comm c); // needs MPI_Init; a communicator of one rank is one rank

  bool distributed() const { return ranks_ > 1; }
  int rank() const { return rank_; }
  int ranks() const { return ranks_; }
  MPI_Comm communicator() const { return comm_; } // MPI_COMM_NULL without distribute

  // ---- ownership: every rank one contiguous node range, ascending in rank order -------------
  // First slab of each rank (P + 1 entries, the last = slab count) that balances each rank's
  // work, its recomputed slabs included: equal shares of the work, then each cut moved between
  // its neighbours to where the larger of its two ranks' costs is least (a few sweeps; a tie
  // keeps the cut, then the first strictly better position wins). The same on every rank.
  std::vector<std::size_t> balance_slabs(const SlabCosts& c) const;
  void set_node_ranges(std::vector<int> first_node, std::vector<int> node_count);
  int owner_of(std::size_t node) const;
  const std::vector<int>& node_counts() const { return node_count_; }
  const std::vector<int>& node_offsets() const { return node_offset_; }

  // ---- reductions over the ranks (exact: nothing rounds) ------------------------------------
  double min(double v) const;
  double max(double v) const;
  std::int64_t min(std::int64_t v) const;
  std::uint64_t sum(std::uint64_t v) const; // mod 2^64
  bool all(bool v) const;
  bool any(bool v) const;
  void min(double* v, std::size_t n) const;
  void max(double* v, std::size_t n) const;
  void max(std::uint8_t* v, std::size_t n) const;
  // MPI_SUM of per-rank arrays in which each entry has at most one contributing rank (the
  // others add exact zeros), hence exact.
  void sum_of_exclusive(double* v, std::size_t n) const;
  void sum_of_exclusive(float* v, std::size_t n) const;

  // ---- sums and hashes along the ranks (the one-rank value on any rank count) -------------
  // acc (n values) arrives from the rank before, add(acc) continues it with this rank's part,
  // it goes on to the next; then every rank gets the last rank's.
  template <class F> void sum_along_ranks(double* acc, int n, F&& add) const {
    if (distributed() && rank_ > 0) receive(acc, std::size_t(n), rank_ - 1, tag_sum);
    add(acc);
    if (distributed()) {
      if (rank_ + 1 < ranks_) send(acc, std::size_t(n), rank_ + 1, tag_sum);
      broadcast(acc, std::size_t(n), ranks_ - 1);
    }
  }
  // A sequential value (a byte hash) over `passes` rows, each row split across the ranks in
  // rank order: part(k, v) continues v over this rank's part of row k; the last rank hands it
  // back to rank 0 for the next row. Every rank returns the final value.
  template <class F> std::uint64_t pass_round(std::size_t passes, std::uint64_t v, F&& part) const {
    if (!distributed()) {
      for (std::size_t k = 0; k < passes; ++k) v = part(k, v);
      return v;
    }
    const int last = ranks_ - 1;
    for (std::size_t k = 0; k < passes; ++k) {
      if (rank_ > 0)
        receive(&v, 1, rank_ - 1, tag_hash);
      else if (k > 0)
        receive(&v, 1, last, tag_hash);
      v = part(k, v);
      if (rank_ < last)
        send(&v, 1, rank_ + 1, tag_hash);
      else if (k + 1 < passes)
        send(&v, 1, 0, tag_hash);
    }
    broadcast(&v, 1, last);
    return v;
  }

  // ---- data movement ------------------------------------------------------------------------
  template <class T> void broadcast(T* v, std::size_t n, int root) const;
  template <class T> void send(const T* v, std::size_t n, int to, int tag) const;
  template <class T> void receive(T* v, std::size_t n, int from, int tag) const;
  // every rank's `mine`, concatenated in rank order, on every rank
  template <class T> std::vector<T> all_gather(const std::vector<T>& mine) const;
  // the same, on `root` only (empty elsewhere)
  template <class T> std::vector<T> gather(const std::vector<T>& mine, int root) const;
  // data[node] of every node from its owner (set_node_ranges), in place, on every rank
  template <class T> void all_gather_nodes(T* data) const;
  // to_rank[q] goes to rank q; returns what each rank sent to this one ([q] from rank q)
  template <class T>
  std::vector<std::vector<T>> exchange(const std::vector<std::vector<T>>& to_rank) const;
  // Point-to-point exchange of `width` doubles per node with each peer, all messages in flight
  // at once: recv_count[q] nodes arrive from q into recv (rank after rank), send_count[q] nodes
  // leave for q from send (rank after rank).
  void exchange_halo(const std::vector<std::size_t>& recv_count, double* recv,
                     const std::vector<std::size_t>& send_count, const double* send,
                     std::size_t width) const;

private:
  static constexpr int tag_hash = 11, tag_sum = 13, tag_halo = 7;
  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0, ranks_ = 1;
  std::vector<int> node_count_, node_offset_;
};

} // namespace periscale::peridynamics

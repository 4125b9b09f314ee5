#pragma once
// The ranks of one distributed system: its communicator, which rank owns which nodes, the cut of
// the x-slabs into per-rank runs (balance_slabs), where each node lives on this rank (the bond
// and property windows, the ghosts, one slot map), the per-step halo exchange and share_nodes,
// and every collective operation the physics needs. Physics code (System, the measurements, the
// impact driver) calls these, never MPI: the MPI calls of the peridynamics library live here and in
// the checkpoint writer only (tests/check_mpi_rooms.sh says so).
//
// What makes the results bit-identical on any rank count is in these operations:
//   - min, max, all, any and integer sums round nothing, so their order does not matter;
//   - sum_along_ranks / pass_round continue one running value rank after rank (rank order = node
//     order), so a floating-point sum or a byte hash is the one-rank value;
//   - gathers concatenate in rank order (= node order).
// One exception is named as such: sum_of_exclusive adds with MPI_SUM, right only where every
// entry has at most one rank that contributes a value other than an exact zero.
#include "periscale/peridynamics/lattice.h"

#include <mpi.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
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
  Domain() = default; // one rank, no MPI
  // Spreads this domain over comm's ranks (needs MPI_Init; a communicator of one rank is one
  // rank); where the nodes live is kept until the caller sets it anew.
  void set_communicator(MPI_Comm c);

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

  // ---- where the nodes live on this rank ---------------------------------------------------
  // Own nodes: the node range [own_begin, own_end) this rank integrates; per body b its slabs
  // [owned_slabs[2b], owned_slabs[2b + 1]) (equal: none). One rank: every node.
  void set_owned(std::size_t begin, std::size_t end, std::vector<std::size_t> owned_slabs);
  std::size_t own_begin() const { return own_begin_; }
  std::size_t own_end() const { return own_end_; }
  bool owns(std::size_t i) const { return i >= own_begin_ && i < own_end_; }
  const std::vector<std::size_t>& owned_slabs() const { return slab_own_; }
  // Node range of the owned slabs and `margin` slabs more each side, per body (the rank's slabs
  // are one run across the bodies, so the union is one range; a rank without slabs: empty at
  // own_begin).
  std::array<std::size_t, 2> owned_slabs_and(const std::vector<BodyLattice>& bodies,
                                             std::size_t margin) const;
  // Bond window: the nodes whose per-bond arrays this rank holds, entry (i, k) at
  // bond_slot(i, k) (K rows of bond_stride).
  void set_bond_window(std::size_t lo, std::size_t hi) { bond_lo_ = lo, bond_stride_ = hi - lo; }
  std::size_t bond_lo() const { return bond_lo_; }
  std::size_t bond_stride() const { return bond_stride_; }
  bool in_bond_window(std::size_t i) const { return i >= bond_lo_ && i - bond_lo_ < bond_stride_; }
  std::size_t bond_slot(std::size_t i, std::size_t k) const {
    return k * bond_stride_ + (i - bond_lo_);
  }
  // Property window: the nodes whose properties and reference positions this rank holds, node i
  // at [i - property_lo]; the kinematic arrays (px .. vz) hold it and then the ghosts.
  void set_property_window(std::size_t lo, std::size_t hi) {
    property_lo_ = lo, property_stride_ = hi - lo;
  }
  std::size_t property_lo() const { return property_lo_; }
  std::size_t property_stride() const { return property_stride_; }
  bool in_property_window(std::size_t i) const {
    return i >= property_lo_ && i - property_lo_ < property_stride_;
  }
  // The one slot map: index of node i in the kinematic arrays, i - property_lo in the property
  // window, property_stride + g for ghost g; a node this rank does not hold is a logic_error.
  std::size_t slot(std::size_t i) const {
    return in_property_window(i) ? i - property_lo_ : ghost_slot(i);
  }
  // Ghosts: nodes beyond the property window whose positions and velocities this rank holds,
  // ascending (the contact partners there, whose positions come every step, and the nodes
  // share_nodes asked for, kept for good).
  const std::vector<std::uint32_t>& ghosts() const { return ghost_; }
  const std::vector<std::uint32_t>& shared_ghosts() const { return shared_ghost_; }
  // The new ghost set (ascending); each array (the property window, then the old ghosts) is
  // laid out for it: the values of the nodes held before kept, new ones NaN. (The halo's slots
  // follow at the next plan_halo.)
  void set_ghosts(std::vector<std::uint32_t> ghosts,
                  std::initializer_list<std::vector<double>*> kinematic);

  // ---- the halo: positions received every step ----------------------------------------------
  // Slabs each side whose positions a rank receives every step (besides its contact partners).
  void set_halo_slabs(std::size_t n) { halo_slabs_ = n; }
  std::size_t halo_slabs() const { return halo_slabs_; }
  // Plans the exchange (collective): `need` (ascending, none owned here, every one held: window
  // or ghost) arrive every step from their owners, who learn here what to send.
  void plan_halo(const std::vector<std::uint32_t>& need);
  // Positions of the planned nodes from their owners, into this rank's slots (per step).
  void exchange_positions(double* x, double* y, double* z);
  // share_nodes: the owners' current values of the listed nodes (six arrays: px .. vz) on
  // every rank (collective); a listed node beyond the property window becomes a ghost for good.
  // Returns whether the ghost set changed (the caller's slots of ghosts move with it).
  bool share_nodes(const std::vector<std::size_t>& nodes,
                   const std::array<std::vector<double>*, 6>& kinematic);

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
  std::size_t own_begin_ = 0, own_end_ = 0;
  std::vector<std::size_t> slab_own_;
  std::size_t bond_lo_ = 0, bond_stride_ = 0, property_lo_ = 0, property_stride_ = 0;
  std::size_t halo_slabs_ = 0;
  std::vector<std::uint32_t> ghost_, shared_ghost_;
  std::size_t ghost_slot(std::size_t i) const;
  // per step: node indices this rank receives from / sends to each rank, and where they land
  std::vector<std::vector<std::uint32_t>> recv_nodes_, send_nodes_;
  std::vector<std::size_t> recv_count_, send_count_; // their sizes
  std::vector<std::uint32_t> recv_slot_;             // slots of recv_nodes_, rank after rank
  std::vector<double> recv_buf_, send_buf_;
  void refresh_received_slots();
};

} // namespace periscale::peridynamics

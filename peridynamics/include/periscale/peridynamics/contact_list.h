#pragma once
// The contact Verlet list: every pair of nodes closer than their contact distance plus a skin,
// except family pairs (bonded or broken, handled in the bond kernel), in CSR form with each
// node's partners sorted by index (the summation order never depends on the cell layout).
// Built in named steps (build() runs them in order):
//   1. bin_nodes:  cell grid of the current positions; a dense grid (counting sort) when the
//                  bounding box is compact, sorted keys and an open-addressing table of the
//                  occupied cells when fragments have spread far (any spread works);
//   2. mark_moved: nodes that may have come within reach of a non-family node of their body
//                  (displacement from the centre of the body's displacement box above half the
//                  lattice margin), and the cells and bodies holding one;
//   3. search:     for each searched node, the 27 neighbour cells (runs in cell order, distances
//                  in one vectorized loop), one buffer per thread joined in node order;
//   4. assemble:   the CSR arrays.
// The list is exactly the one a full search finds (test
// ContactListMatchesBruteForceDenseAndSparse). Only the nodes [search_begin, search_end) get
// partners, and only the candidate nodes are binned: a rank of a domain decomposition lists its
// own nodes and bins them with the nodes of other ranks that lie within reach of its nodes'
// bounding box (System::build_contact_list), so that its scratch scales with its share of the
// nodes. The list is exact for any candidate set that holds every node within reach of a searched
// node: the skips of steps 2 and 3 hold for any centre of the displacement box and for boxes of
// the candidates only (contact_list.cc says why).
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace periscale::peridynamics {

struct ContactSearch {
  std::size_t nodes = 0, bodies = 1;
  std::size_t search_begin = 0, search_end = 0; // nodes whose partners are listed
  // the nodes binned: candidates[0 .. candidate_count), which must start with search_begin,
  // search_begin + 1, ..., search_end - 1 (then any others); null: every node, and search_begin 0
  const std::uint32_t* candidates = nullptr;
  std::size_t candidate_count = 0;
  // current positions [m]: node i's at px[i - position_first] for the searched nodes (and for
  // every node when candidates is null); the other candidates' (s >= own) at other_p[3 (s -
  // own) + 0, 1, 2]
  const double *px = nullptr, *py = nullptr, *pz = nullptr;
  std::size_t position_first = 0;
  const double* other_p = nullptr;
  // reference positions [m]: node i's at rx[i - reference_first] for the searched nodes (and
  // for every node when candidates is null); the other candidates' (candidates[s], s >= own =
  // search_end - search_begin) at other_rx[s - own], so that a rank needs to hold them only
  // for its own nodes (plus a window) and the candidates from other ranks
  const double *rx = nullptr, *ry = nullptr, *rz = nullptr;
  std::size_t reference_first = 0;
  const double *other_rx = nullptr, *other_ry = nullptr, *other_rz = nullptr;
  const std::uint8_t* active = nullptr;
  const std::uint8_t* node_body = nullptr;
  // per body: first node and lattice size n[0..2] (3 per body; lattice coordinates of a node
  // follow from its index, none are stored)
  const std::size_t* body_first = nullptr;
  const std::size_t* body_n = nullptr;
  double spacing = 0.;          // h [m]
  double skin = 0.;             // Verlet skin [m]
  double max_distance = 0.;     // largest contact distance [m]
  double distance_factor = 0.9; // d_ij = min(factor |X_i - X_j|, max_distance)
  double horizon_factor = 3.;   // family: lattice distance <= horizon_factor h
  double max_perturbation = 0.; // bound on |reference - lattice position| [m]
};

class ContactList {
public:
  // searched node i's partners are j[start[i - first] .. start[i - first + 1]), their contact
  // distances d [m]; first = ContactSearch::search_begin
  std::vector<std::size_t> start;
  std::size_t first = 0;
  std::size_t begin(std::size_t i) const { return start[i - first]; }
  std::size_t end(std::size_t i) const { return start[i - first + 1]; }
  bool built() const { return !start.empty(); }
  std::vector<std::uint32_t> j;
  std::vector<double> d;

  void build(const ContactSearch& in);

private:
  void bin_nodes();
  void mark_moved();
  void search();
  void assemble();

  std::pair<const std::uint32_t*, const std::uint32_t*> cell_range(std::uint64_t c) const;
  std::int64_t cell_of(double x, int a) const;
  std::uint64_t key(std::int64_t a, std::int64_t b, std::int64_t c) const {
    return std::uint64_t((a * nc_[1] + b) * nc_[2] + c);
  }
  bool same_family(std::size_t i, std::size_t j) const;
  // reference position of candidate s, node i (ContactSearch::rx says where it is held)
  std::array<double, 3> reference(std::size_t s, std::size_t i) const {
    if (!in_.candidates || s < in_.search_end - in_.search_begin) {
      const std::size_t w = i - in_.reference_first;
      return {in_.rx[w], in_.ry[w], in_.rz[w]};
    }
    const std::size_t o = s - (in_.search_end - in_.search_begin);
    return {in_.other_rx[o], in_.other_ry[o], in_.other_rz[o]};
  }
  // current position of candidate s, node i (ContactSearch::px says where it is held)
  std::array<double, 3> position(std::size_t s, std::size_t i) const {
    if (!in_.candidates || s < in_.search_end - in_.search_begin) {
      const std::size_t w = i - in_.position_first;
      return {in_.px[w], in_.py[w], in_.pz[w]};
    }
    const double* p = in_.other_p + 3 * (s - (in_.search_end - in_.search_begin));
    return {p[0], p[1], p[2]};
  }
  bool near_other_body(std::size_t s, std::size_t i) const;
  bool needs_search(std::size_t i, std::size_t s, std::int64_t c0, std::int64_t c1,
                    std::int64_t c2) const;

  ContactSearch in_;
  std::size_t M_ = 0; // candidates binned
  std::size_t node(std::size_t s) const { return in_.candidates ? in_.candidates[s] : s; }
  // grid
  double lo_[3] = {0., 0., 0.}, cell_ = 1.;
  std::int64_t nc_[3] = {1, 1, 1};
  double cells_ = 1.;
  bool dense_ = true;
  int table_bits_ = 1;
  double reach2_ = 0.;
  int m2_ = 0;
  std::vector<std::array<double, 6>> box_; // per body: current bounding box
  std::vector<std::uint8_t> body_moved_;
  // scratch, kept between builds (fresh memory costs page faults on every build)
  std::vector<std::uint64_t> node_key_, sorted_keys_;
  std::vector<std::uint32_t> cell_start_, order_, fill_, count_;
  std::vector<std::vector<std::uint32_t>> partners_;
  std::vector<std::vector<double>> partner_distance_;
  std::vector<double> sx_, sy_, sz_;  // positions in cell order
  std::vector<std::uint64_t> ukey_;   // sparse layout: occupied cells
  std::vector<std::uint32_t> ustart_; // and their runs in order_
  std::vector<std::int32_t> table_;
  std::vector<std::uint8_t> moved_, hot_; // per candidate, per dense cell
  // node_key_ and moved_ are per candidate (index s: node(s)); order_ holds the candidates in
  // cell order, sx_.. their positions in that order
};

} // namespace periscale::peridynamics

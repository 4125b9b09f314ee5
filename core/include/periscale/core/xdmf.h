#pragma once
// The one XDMF writer of periscale (XDMF 3, read by ParaView's XDMF3 and legacy readers).
// Every grid carries its node coordinates explicitly (an N x 3 HDF5 dataset, x y z [m]):
//  - lattices (random fields, bound fields) are structured grids (2DSMesh/3DSMesh) whose
//    Dimensions are the storage shape, slowest first. Our arrays are (x, y, z) with z fastest,
//    the reverse of ParaView's x-fastest image layout; with explicit coordinates each node still
//    lands where it is, so fields of one body from different workflows overlap in ParaView.
//  - peridynamic nodes are point sets (Polyvertex, one vertex cell per node).
// No hyperslabs (ParaView's XDMF3 reader drops them): every attribute is a whole dataset.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace periscale::xdmf {

enum class NumberType { float64, float32, int32, uint8 };

// An HDF5 dataset, referenced as FILE:/DATASET (FILE relative to the XDMF file's folder).
struct Data {
  std::string file, dataset;
  std::vector<std::uint64_t> dims;
  NumberType type = NumberType::float64;
};

struct Attribute {
  std::string name;
  Data data; // one value per node (dims {N}: a scalar), or three ({N, 3}: a vector)
};

struct Grid {
  std::string name;
  std::vector<std::uint64_t> lattice_dims; // storage shape, slowest first; empty: a point set
  Data coordinates;                        // N x 3 [m]
  std::vector<Attribute> attributes;
  double time = NAN; // its time in a temporal collection [s] (or realization index)
  // A point set's cells: int32 node indices 0..N-1 ({N}), one vertex cell each (required for
  // point sets: ParaView's XDMF3 reader draws no point set without them).
  Data connectivity = {};
};

// 0, 1, ..., n-1: the connectivity dataset of a point set of n nodes.
std::vector<std::int32_t> vertex_connectivity(std::uint64_t n);

// One grid, or a collection of grids: temporal (a time series, or realizations as steps) or
// spatial (several grids at once).
enum class Collection { none, temporal, spatial };

std::string to_xml(const std::string& name, const std::vector<Grid>& grids, Collection kind);
// Validates (dims agree with the node count, times present for a temporal collection) and
// writes atomically.
void write(const std::string& xdmf_path, const std::string& name, const std::vector<Grid>& grids,
           Collection kind);

} // namespace periscale::xdmf

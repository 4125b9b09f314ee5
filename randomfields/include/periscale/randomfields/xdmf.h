#pragma once
// The one XDMF writer of periscale (XDMF 3, read by ParaView's XDMF3 and legacy readers).
// Every grid carries its node coordinates explicitly (an N x 3 HDF5 dataset, x y z [m]):
//  - lattices (random fields, bound fields) are structured grids (2DSMesh/3DSMesh) whose
//    Dimensions are the storage shape, slowest first. Our arrays are (x, y, z) with z fastest,
//    the reverse of ParaView's x-fastest image layout; with explicit coordinates each node still
//    lands where it is, so fields of one body from different workflows overlap in ParaView.
//  - peridynamic nodes are point sets (Polyvertex).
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
  Data data; // one value per node
};

struct Grid {
  std::string name;
  std::vector<std::uint64_t> lattice_dims; // storage shape, slowest first; empty: a point set
  Data coordinates;                        // N x 3 [m]
  std::vector<Attribute> attributes;
  double time = NAN; // its time in a temporal collection [s] (or realization index)
};

// One grid, or a collection of grids: temporal (a time series, or realizations as steps) or
// spatial (several grids at once).
enum class Collection { none, temporal, spatial };

std::string to_xml(const std::string& name, const std::vector<Grid>& grids, Collection kind);
// Validates (dims agree with the node count, times present for a temporal collection) and
// writes atomically.
void write(const std::string& xdmf_path, const std::string& name, const std::vector<Grid>& grids,
           Collection kind);

} // namespace periscale::xdmf

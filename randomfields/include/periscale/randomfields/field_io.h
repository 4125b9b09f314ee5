#pragma once
// Random-field files: realizations on a lattice as HDF5 (with XDMF for ParaView), on the
// foundation's h5::File (periscale/core/hdf5_io.h).
#include "periscale/core/hdf5_io.h"
#include "periscale/randomfields/lattice.h"

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace periscale::randomfields {

struct FieldFileMetadata {
  std::map<std::string, std::string> text; // e.g. model, marginal, parameters, git revision
  std::map<std::string, double> numbers;   // e.g. correlation_length_m, tau
  std::uint64_t seed = 0;
  std::string field_units = "1"; // units of the field values (the "units" of their datasets)
};

// Writes realizations (each lattice.size() values) to `path` (HDF5): /fields/r<k> per
// realization, /realizations (n, nx[, ny[, nz]]) as a virtual view of them, /lattice_xyz_m
// (node coordinates for ParaView), spacing, lattice and metadata as attributes.
void write_fields_h5(const std::string& path, const Lattice& lattice,
                     const std::vector<std::vector<double>>& realizations,
                     const FieldFileMetadata& meta);
// XDMF that shows each realization as a grid of a collection, reading the HDF5 file (by its
// file name relative to the XDMF file). 2D and 3D lattices.
void write_fields_xdmf(const std::string& xdmf_path, const std::string& h5_file_name,
                       const Lattice& lattice, std::size_t n_realizations,
                       const std::string& attribute_name = "field");

// "/fields/r<k>": the dataset of realization k in a field file.
std::string realization_dataset(std::size_t k);
// Node coordinates of a lattice in storage order (x slowest, z fastest), N x 3 [m], origin 0:
// the XDMF geometry that puts every node where it is (see xdmf.h).
std::vector<double> lattice_coordinates(const Lattice& lattice, std::array<double, 3> origin = {});

} // namespace periscale::randomfields
